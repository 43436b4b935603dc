"""Write a campaign of single objects at random positions and rotations.

Two sets are drawn with different seeds: ``tuning`` (seed 7), on which the plus
tree's parameters are set, and ``heldout`` (seed 2027), never used for tuning,
only for reporting::

    python campaigns/make_heldout.py --seed 7 --n 30 --name tuning > campaigns/tuning.yaml
    python campaigns/make_heldout.py --seed 2027 --n 20 > campaigns/heldout.yaml
"""

from __future__ import annotations

import argparse

import numpy as np

from hardware.errors import HardwareInputError
from hardware.sim.objects import OBJECT_TYPES
from hardware.sim.scene import ObjectSpec, Scene


def main() -> None:
    """Draw ``--n`` valid placements in the paper's 60 x 60 cm area and print the campaign."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seed", type=int, default=2027)
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--name", default="heldout", help="campaign name: heldout or tuning")
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    types = list(OBJECT_TYPES)
    held_out = a.name == "heldout"
    use = "never used for tuning" if held_out else "the plus tree is tuned on these"
    lines = [
        f"# {a.name.capitalize()} scenes: {a.n} single objects drawn with seed {a.seed} by",
        f"# `python campaigns/make_heldout.py --seed {a.seed} --n {a.n} --name {a.name}`; {use}.",
        f"name: {a.name}",
        f"description: {a.n} random single-object scenes (seed {a.seed}), "
        + ("held out from tuning" if held_out else "for tuning"),
        "tree: clear_table_plus",
        "reps: 1",
        "scenes:",
    ]
    k = 0
    while k < a.n:
        t = types[int(rng.integers(len(types)))]
        x, y = (float(v) for v in rng.uniform([-0.3, 0.3], [0.3, 0.9]))
        yaw = float(rng.uniform(-90.0, 90.0))
        try:
            Scene.from_objects([ObjectSpec(t, (x, y), yaw)])
        except HardwareInputError:
            continue
        k += 1
        lines.append(
            f"  - {{name: '{a.name} {k:02d} {t}', objects: "
            f"[{{type: {t}, xy: [{x:.3f}, {y:.3f}], yaw_deg: {yaw:.0f}}}]}}"
        )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
