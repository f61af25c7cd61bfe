"""The reference-vs-MuJoCo physics: the one part of ``ddxval.compare`` that knows both built-in
simulators. ``matching`` fills the reference's ``soft`` law in from the twin's options,
``predict`` solves the budget's steps in closed form, ``budget`` walks from the reference to
MuJoCo's equations one difference at a time."""
