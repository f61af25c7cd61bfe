"""How long ``ddxval import-mjcf`` takes to read a differential drive, and to refuse a large model
that is not one (target: a 100-body file refused within 1 s).

    python benchmarks/bench_import.py [--rounds 5]

Three cases, each timed in this process (MuJoCo's parse and compile included, the command's
start-up not): the three test robots of ``tests/robots/``; a 100-body arm (a chain of capsules
on hinges driven by 100 motors: refused as more than two driven wheels); 100 boxes on free
joints (refused as more than one moving body). Medians of the rounds.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from ddxval.errors import ModelError
from ddxval.mjcf.importer import import_mjcf

ROBOTS = Path(__file__).resolve().parent.parent / "tests" / "robots"


def chain_of_links(bodies: int) -> str:
    """An arm of ``bodies`` capsules, each on a hinge driven by a motor."""
    nested = ""
    for index in reversed(range(bodies)):
        nested = (f'<body name="link{index}" pos="0 0 0.1"><joint name="j{index}" axis="0 1 0"/>'
                  f'<geom type="capsule" size="0.01 0.05"/>{nested}</body>')  # fmt: skip
    motors = "".join(f'<motor joint="j{index}"/>' for index in range(bodies))
    return (f'<mujoco><worldbody><geom type="plane" size="1 1 .1"/>{nested}</worldbody>'
            f"<actuator>{motors}</actuator></mujoco>")  # fmt: skip


def loose_boxes(bodies: int) -> str:
    """``bodies`` boxes on free joints above a floor."""
    boxes = "".join(f'<body pos="{index * 0.3} 0 0.2"><freejoint/><geom type="box" '
                    f'size=".1 .1 .1"/></body>' for index in range(bodies))  # fmt: skip
    return f'<mujoco><worldbody><geom type="plane" size="50 50 .1"/>{boxes}</worldbody></mujoco>'


def seconds(path: Path) -> tuple[float, str]:
    """Wall time of one import, and what it said (the robot's name or the refusal)."""
    start = time.perf_counter()
    try:
        said = import_mjcf(path).robot.name
    except ModelError as refusal:
        said = str(refusal).split(": ", 1)[1]
    return time.perf_counter() - start, said


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        cases = {path.stem: path for path in sorted(ROBOTS.glob("*.xml"))}
        for name, text in (("arm of 100 driven links", chain_of_links(100)),
                           ("100 loose boxes", loose_boxes(100))):  # fmt: skip
            cases[name] = Path(folder) / f"{name.replace(' ', '_')}.xml"
            cases[name].write_text(text)
        print("| model | median s | result |\n| --- | --- | --- |")
        for name, path in cases.items():
            runs = [seconds(path) for _ in range(args.rounds)]
            median = statistics.median(t for t, _ in runs)
            print(f"| {name} | {median:.4f} | {runs[0][1][:90]} |")


if __name__ == "__main__":
    main()
