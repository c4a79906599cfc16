"""Print, per real trial with plates in ../shared/data, how many gait cycles are valid for kinetics.

Plates assigned as the pipeline does (by belt on a treadmill, else by the feet's HEE/MT2/MT5 markers),
events and cycles by ``analyse_gait`` (kinematic validity from the markers, no IK). Usage:
``PYTHONPATH=. python tools/count_kinetic_cycles.py [-v]`` (-v: every excluded cycle's reason).
"""
from __future__ import annotations

import sys
import warnings
from pathlib import Path

from gaittool.dynamics.forceplates import ground_reactions
from gaittool.gait.parameters import analyse_gait, is_treadmill
from gaittool.io.read import read_trial
from gaittool.pipeline import _foot_points

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
FILES = ["qualisys-cgm2/ClinicalGaitExample__Gait_CGM2_1.c3d", "qualisys-cgm2/ClinicalGaitExample__Gait_CGM2_2.c3d",
         "qualisys-cgm2/GaitWithFunctionalKnee__Gait_FB_CGM2_2.c3d",
         "qualisys-cgm2/WithForceData__processed__Gait_CGM2_1.c3d",
         "qualisys-cgm2/ClinicalGaitExample__processed__Gait_CGM2_2.c3d",
         "qualisys-cgm2/WithNewPafFields__Gait_CGM2_1.c3d", "cadop-pyCGM/Movement_trial.c3d",
         "fukuchi-wbds/WBDS01walkT01.c3d"]


def main(verbose: bool) -> None:
    for name in FILES:
        path = DATA / name
        if not path.exists():
            print(f"{name}: absent")
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            trial = read_trial(path)
            treadmill = is_treadmill(trial.markers, rate_hz=trial.rate, belt_speeds=trial.belt_speeds)
            grf = ground_reactions(trial, foot_points=None if treadmill else _foot_points(trial),
                                   assign_by_belt=treadmill)
            cycles = analyse_gait(trial, grf=grf).cycles
        n = {s: sum(c.valid_kinetics for c in cycles if c.side == s) for s in "LR"}
        print(f"{name}: {len(cycles)} cycles, {sum(c.valid_kinematics for c in cycles)} valid kinematic, "
              f"{n['L'] + n['R']} valid kinetic (L {n['L']}, R {n['R']})")
        if verbose:
            for c in cycles:
                if c.valid_kinematics and not c.valid_kinetics:
                    print(f"    {c.side} {c.start:.2f}-{c.end:.2f} s: {c.reason}")


if __name__ == "__main__":
    main("-v" in sys.argv)
