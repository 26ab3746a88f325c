"""Why a trained agent misses a large target: episodes of one story's checkpoint on that story's
target at one size, from the same kind of random start poses as training, with the training's
uniform exploration noise of half-width --sigma and without it. For the misses against the
reaches: how far the start pose and the final pose lie from a joint limit, and how far the
fingertip ends from the target (issue 14's question: start poses near a limit, the arm
pushing against one, or the noise).

    MUJOCO_GL=disable python bench/misses.py RUN_DIR STORY [--size 0.06] [--episodes 200]
        [--sigma 0.05] [--seed 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from arm_reach.agents import load_agent
from arm_reach.env import make_env
from arm_reach.io import read_csv


def episodes(env, agent, target, size, n, sigma, rng) -> list[dict]:
    phys = env.physics
    ranges = phys.joint_ranges()
    limited = phys.joint_limited()

    def to_limit(q):  # degrees to the nearest limit of a limited joint (inf if none is)
        d = np.minimum(q - ranges[:, 0], ranges[:, 1] - q)[limited]
        return float(np.rad2deg(d.min())) if d.size else np.inf

    out = []
    for _ in range(n):
        env.task.target_position, env.task.target_size = target, size
        ts = env.reset()
        q0 = phys.joint_angles()
        steps = 0
        while not ts.last():
            a = agent.act(ts.observation["observation"])
            if sigma:
                a = np.clip(a + rng.uniform(-sigma, sigma, a.shape), -1, 1)
            ts = env.step(a)
            steps += 1
        q = phys.joint_angles()
        out.append({"reached": ts.discount == 0.0, "steps": steps,
                    "start_to_limit": to_limit(q0), "end_to_limit": to_limit(q),
                    "end_distance": phys.finger_to_target_distance(),
                    "last_start": float(q0[-1]), "last_end": float(q[-1])})
    return out


def summary(rows: list[dict], label: str) -> None:
    ok = np.array([r["reached"] for r in rows])
    print(f"{label}: {ok.sum()} of {len(rows)} reached ({ok.mean():.2f})")
    # the side the last joint (the 2-DoF arm's elbow) bends to when the target is reached
    side = np.sign(np.median([r["last_end"] for r in rows if r["reached"]])) if ok.any() else 0
    for name, pick in (("reached", ok), ("missed", ~ok)):
        if not pick.any():
            continue
        sel = [r for r, p in zip(rows, pick) if p]
        steps, dist = (float(np.median([r[k] for r in sel])) for k in ("steps", "end_distance"))
        near = np.mean([r["start_to_limit"] < 10 for r in sel])
        at = np.mean([r["end_to_limit"] < 2 for r in sel])
        other = np.mean([np.sign(r["last_start"]) == -side for r in sel])
        print(f"  {name:8s} {len(sel):4d}: steps {steps:.0f} (median); start within 10 deg "
              f"of a limit {near:.2f}; start with the last joint bent to the other side than "
              f"at the reaches' ends {other:.2f}; end within 2 deg of a limit {at:.2f}; "
              f"fingertip ends {dist * 100:.1f} cm from the target centre (median)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("run", type=Path)
    p.add_argument("story", type=int)
    p.add_argument("--size", type=float, default=0.06)
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--sigma", type=float, default=0.05)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    torch.set_num_threads(1)  # small forward passes; more threads only contend for the cores
    agent, config = load_agent(args.run / "checkpoints" / f"story_{args.story:04d}.pt")
    row = next(r for r in read_csv(args.run / "stories.csv") if int(r["story"]) == args.story)
    target = np.array([float(row[f"target_{k}"]) for k in "xyz"])
    print(f"{args.run.name}, story {args.story} (solved {row['solved']}), target {target[:2]}, "
          f"size {args.size} m, the agent at the story's end")
    for sigma in (args.sigma, 0.0):
        env = make_env(config.env.arm, seed=args.seed, config=config.env)
        rows = episodes(env, agent, target, args.size, args.episodes, sigma,
                        np.random.default_rng(args.seed))
        summary(rows, f"noise half-width {sigma}")


if __name__ == "__main__":
    main()
