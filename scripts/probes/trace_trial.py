"""Trace one nav trial view by view against the truth: where the agent is, where it believes it
is, what it plans and does.

    .venv/bin/python scripts/probes/trace_trial.py runs/nav-ours-s0/checkpoints/last.ckpt \
        --episodes dev --episode A --trial 0 --set execute=replay --set stop_where=node \
        --set stop_steps=2 --set stop_hops=4

Per view: the true pose, its distance and heading error to the goal, the located node and its
recorded pose's error against the true pose (pose truth: for diagnosis only, the agent never
sees it), that node's path cost to the goal, the action, and the agent's goal scores. The
trial is the evaluator's (same jitter seed as ``vaimitate evaluate``). It showed the spin: with
the old settings (the command above) on dev episode A the robot bumped at step 24 and then
turned left and right in place at one spot until the end, re-localising at every view on
nodes of different segments (some 0.1-0.2 m off, some look-alikes 1-6.5 m off) whose plans
turned opposite ways.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig, NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.navigate.agents import STOP
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.episodes import check_episode, load_episodes
from vaimitate.navigate.evaluate import build_agents, check_environment
from vaimitate.navigate.trials import jittered_start
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description


def nav_settings(pairs: list[str]) -> NavConfig:
    base = NavConfig()
    values = {}
    for kv in pairs:
        key, value = kv.split("=", 1)
        values[key] = type(getattr(base, key))(value)
    return dataclasses.replace(base, **values)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--episodes", default="dev")
    ap.add_argument("--episode", default="A")
    ap.add_argument("--trial", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], help="nav.* settings, key=value")
    args = ap.parse_args()
    cfg = dataclasses.replace(EvalConfig(episodes=args.episodes), nav=nav_settings(args.set))
    agents, systems = build_agents(["nav"], [args.checkpoint], cfg)
    agent = agents[0]
    poses = load_catalog(agent.memory.source).pose
    room, raw = load_episodes(args.episodes)
    index = [e.name for e in raw].index(args.episode)
    with world_from_description(check_environment(systems, room)) as world:
        ep = check_episode(world, raw[index], cfg)
        rng = np.random.default_rng([cfg.seed, index, args.trial])
        start = jittered_start(world, ep, cfg, rng)
        goal_view = to_model_view(world.camera.render(*ep.goal)[None])[0]
        world.robot.set_pose(*start)
        agent.reset(goal_view, rng)
        gm, gd = pose_error(poses[agent.goal_nodes], np.asarray(ep.goal))
        print(
            f"{ep.name}: shortest {ep.path} actions; goal nodes off by {np.round(gm, 2)} m, "
            f"{np.round(gd)} deg"
        )
        for step in range(cfg.max_steps):
            pose = world.pose
            action = agent.act(to_model_view(world.render()[None])[0])
            m, deg = pose_error(poses[agent.node], np.asarray(pose))
            to_m, to_deg = pose_error(np.asarray(pose), np.asarray(ep.goal))
            near, reach = agent.goal_p
            print(
                f"{step:3d} pose ({pose[0]:5.2f}, {pose[1]:5.2f}, {math.degrees(pose[2]):5.0f})"
                f"  goal {to_m:4.2f} m {to_deg:4.0f} deg  node {agent.node:6d} off {m:4.2f} m"
                f" {deg:4.0f} deg  cost {agent.to_goal[agent.node]:6.1f}  action {action}"
                f"  P(same) {near:.2f} P(reach) {reach:.2f}"
            )
            if action == STOP:
                break
            if world.step(action):
                agent.bumped()
                print("    bump")


if __name__ == "__main__":
    main()
