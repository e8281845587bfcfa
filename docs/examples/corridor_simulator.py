"""Play the corridor's target against the online observer of `agr-plan run`.

    python docs/examples/corridor_simulator.py [--goal "(passed p3)"] [--step-time 0.2] [-- FLAGS...]

The observer runs in its own process and speaks JSON lines (docs/api.md,
"The online observer"): it prints its action, this script applies it in
the world, moves the target and answers with the atoms that hold after the
step.  The world is the compiled model of the same files -- agr-plan's own
step semantics, so the script needs no corridor of its own -- and the
target's moves are drawn (seeded) from its policy for the chosen goal.
Prints the episode's discounted return; without --goal, the mean over
every goal (the prior of the corridor is uniform).  Flags after ``--`` go
to ``agr-plan run``; the world mirrors ``--target-model``, ``--beta`` and
``--horizon`` of them (other flags change the observer's model only, so
the world would differ from the one it plans for).
"""

from __future__ import annotations

import argparse
import json
import random
import subprocess
import sys

import agr_plan
from agr_plan.application import SolveOptions, build_model
from agr_plan.task.task import bits

FILES = ("domains/corridor/domain.pddl", "domains/corridor/observer.pddl", "domains/corridor/goals.txt")


def play(goal: str, step_time: float, flags: list[str], seed: int = 0) -> float:
    """One episode with the target heading for ``goal``: its discounted return."""
    world, _ = build_model(agr_plan.load(*FILES), _options(flags))
    g = world.task.goal_names.index(goal)
    state = next(s for h, s, _ in world.initial_belief().entries if h == g)
    rng = random.Random(seed)
    command = [sys.executable, "-m", "agr_plan", "run", FILES[0], FILES[1], "--goals", FILES[2],
               "--step-time", str(step_time), *flags]
    observer = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    total, scale = 0.0, 1.0
    for line in observer.stdout:
        message = json.loads(line)
        if message.get("done"):
            break
        [action] = [a for a in world.actions if a.name == message["action"]]
        moves = world.transitions(state, g, action)
        move = rng.choices(moves, weights=[m.probability for m in moves])[0]
        total += scale * move.reward
        scale *= world.discount
        state = move.state
        atoms = world.task.atoms  # the state's two bits past them record the goal rewards paid
        observer.stdin.write(json.dumps({"atoms": [atoms[i] for i in bits(state) if i < len(atoms)]}) + "\n")
        observer.stdin.flush()
    observer.stdin.close()
    if observer.wait() != 0:
        raise SystemExit(f"agr-plan run exited {observer.returncode}")
    return total


def _options(flags: list[str]) -> SolveOptions:
    """The world's model options from the observer's flags (the few this script knows)."""
    kw: dict = {}
    pairs = dict(zip(flags[::2], flags[1::2]))
    if "--target-model" in pairs:
        kw["target_model"] = pairs["--target-model"]
    if "--beta" in pairs:
        kw["target_parameters"] = {"beta": float(pairs["--beta"])}
    if "--horizon" in pairs:
        kw["horizon"] = int(pairs["--horizon"])
    return SolveOptions(**kw)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goal", help="the target's goal, e.g. '(passed p3)' (default: every goal, the mean)")
    ap.add_argument("--step-time", type=float, default=0.2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("flags", nargs="*", help="flags for agr-plan run (after --)")
    args = ap.parse_args()
    goals = [args.goal] if args.goal else list(agr_plan.load(*FILES).goals)
    returns = [play(str(goal), args.step_time, args.flags, args.seed) for goal in goals]
    for goal, r in zip(goals, returns):
        print(f"{goal}: {r:.4f}")
    print(f"mean return: {sum(returns) / len(returns):.4f} over {len(returns)} goal(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
