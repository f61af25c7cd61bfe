"""The comparison suite: runs the bond-graph reference and the MuJoCo twin on identical
scenarios, measures how their trajectories diverge, logs to Rerun and writes a report."""
