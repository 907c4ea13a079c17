"""Can a policy on φ find far goals when its labels point the way? (issue 8)

    python scripts/probes/policy_graph.py runs/px-ours-s0/checkpoints/last.ckpt \
        --out results/probes/policy-graph-s0 --labels map --goals 2000 --arm phi

The README's reading of the policy ablation is that far goals need what the nav stack has and
the policy lacks, a map: behaviour cloning of a random walk says where the goal is only over
its last few steps. This probe gives the policy the map's word instead. For goal frames drawn
from the training segments (and a fifth as many from the validation segments, to score), the
nav stack of the same checkpoint (``make_nav_agent``; no pose is read) gives every frame the
set of moves that start a shortest way to the goal frame, and the actions on that way
(``--labels``):

- ``map``: the drive's lattice on the metric map (map_drive.py: the free space of the frames'
  map poses, the drive's goal tolerances);
- ``graph``: the cheapest path through the graph of recorded actions and learned loop closures
  (a closure followed one hop). It follows the explorer's segments.

A fresh policy is trained on (features of the frame, of the goal) -> that set, on the frozen
features of the checkpoint, with no previous action. Arms (``--arm``):

- ``phi``: ``models.MLPPolicy`` (the fit's ``policy_net=mlp``) on φ;
- ``no-goal``: the same with the goal zeroed, the control: what the frame alone says
  (``no-goal-wide``: through ``WideNet``, the control of the wide arms);
- ``phi-wide``: φ through the wider net of ``WideNet``: is it the policy's capacity?
- ``emb-wide``: the nav stack's own unit features (the reach stage's pixel embeddings, which
  it localises by) through the same wide net: is it the representation?
- ``lstm``: the paper's LSTM policy on windows of T frames of a segment toward one goal,
  every step labelled;
- ``map``: the positive control, the *map* poses of frame and goal (the stack's pose graph,
  not the recorded poses) in place of φ, through ``WideNet`` (512 wide, no difference): how
  much of the labels a policy that knew where both are could learn.

Printed: accuracy (the argmax in the optimal set) on validation-segment frames toward the
validation goals, by actions to the goal. It saves the net (``OUT/net-*.pt``, for
policy_graph_loop.py) and, for ``phi`` and ``lstm``, ``OUT/policy-ARM.ckpt``: the checkpoint
with its policy replaced (``policy_net``, ``prev_action=none``), for the policy agents:

    vaimitate evaluate --agent ours --checkpoint OUT/policy-phi.ckpt --episodes near \
        --trials 5 --videos 0 --out OUT/near

The figures and their reading: docs/policy-ablation.md, "Labels from the map".
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from common import load, parser  # scripts/probes/common.py
from scipy.sparse import csgraph
from torch import nn

from vaimitate.config import NavConfig
from vaimitate.models.policy import MLPPolicy, Policy
from vaimitate.navigate.macros import FORWARD, LEFT, RIGHT
from vaimitate.navigate.map_agent import MapNavAgent
from vaimitate.navigate.map_drive import FreeSpace, Lattice
from vaimitate.navigate.memory import SAME_PLACE, TopoMemory
from vaimitate.navigate.nav_build import data_folder, make_nav_agent, node_features

BINS = (0, 2, 5, 10, 20, 40, 60, 100)
"""bins of the report: actions on the cheapest path (loop closures are no action)"""


def bit_mask(hit: np.ndarray) -> np.ndarray:
    """(F, 3) bool, a column per action (0 forward, 1 right, 2 left) -> (F,) uint8 bit masks."""
    return (hit * np.array([1, 2, 4])).sum(1).astype(np.uint8)


def optimal_actions(graph: TopoMemory, to_goal: np.ndarray) -> np.ndarray:
    """to_goal: (F,) path cost to one goal -> (F,) uint8 bit mask of the actions (0 forward,
    1 right, 2 left) that start a cheapest path; a loop closure is followed one hop (its
    frame's own actions, at the closure's cost). 0 where the goal is unreachable or here."""
    cost = graph.cost
    src = np.repeat(np.arange(cost.shape[0]), np.diff(cost.indptr))
    dst, w, lab = cost.indices, cost.data, graph.label
    val = w + to_goal[dst]
    q = np.full((cost.shape[0], 3), np.inf)
    act = (lab >= 0) & (lab < 3)
    np.minimum.at(q, (src[act], lab[act]), val[act])
    same = lab == SAME_PLACE
    q1 = q.copy()
    np.minimum.at(q1, src[same], w[same][:, None] + q[dst[same]])
    best = q1.min(1)
    ok = np.isfinite(best) & (to_goal > 0)
    return bit_mask((q1 <= best[:, None] + 1e-6) & ok[:, None])


def path_actions(to_goal: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """to_goal: (F,) path costs, nxt: (F,) each frame's next frame on its cheapest path (-9999
    at the goal and where there is none) -> (F,) int the actions on that path (edges of cost
    1; a loop closure costs more and is no action), by pointer doubling; large where none."""
    n = len(to_goal)
    root = nxt < 0
    nxt = np.where(root, np.arange(n), nxt)
    with np.errstate(invalid="ignore"):  # inf - inf where there is no path
        step = np.isclose(to_goal - to_goal[nxt], 1.0)
    inc = np.where(root, 0, step).astype(np.int64)
    inc[root & ~(to_goal == 0)] = 10**6  # unreachable
    for _ in range(int(np.ceil(np.log2(n))) + 1):
        inc, nxt = inc + np.where(nxt == np.arange(n), 0, inc[nxt]), nxt[nxt]
    return inc


def graph_labels(graph: TopoMemory, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """goals: (G,) frames -> (G, F) uint8 optimal-action masks and (G, F) uint16 actions on
    the cheapest path (65535 where there is none)."""
    masks = np.zeros((len(goals), graph.cost.shape[0]), np.uint8)
    hops = np.zeros(masks.shape, np.uint16)
    for k, g in enumerate(goals):
        to_goal, pred = csgraph.dijkstra(graph.reverse, indices=int(g), return_predecessors=True)
        masks[k] = optimal_actions(graph, to_goal)
        hops[k] = np.minimum(path_actions(to_goal, pred), 65535)
    return masks, hops


def lattice_labels(
    agent: MapNavAgent, goals: np.ndarray, cfg: NavConfig
) -> tuple[np.ndarray, np.ndarray]:
    """goals: (G,) frames -> (G, F) uint8 masks of the moves that lower the fewest actions to
    the goal's map pose on the drive's lattice (map_drive.py: the free space of the frames'
    map poses, the same tolerances as the drive), and (G, F) uint16 those fewest actions
    (65535 where there is none or the frame lies off the map's largest part)."""
    pose, part = agent.map_pose, agent.map_part
    main = np.bincount(part[part >= 0]).argmax()
    space = FreeSpace(pose[part == main, :2], cfg.drive_free_m)
    lat = Lattice(space, agent.step_m, agent.turn_deg, cfg.drive_clear_m)
    ij, n = space.index(pose[:, :2]), lat.turns
    on = space.inside(ij) & (part == main)
    h = np.round(pose[:, 2] / lat.turn).astype(int) % n
    hi = np.array(lat.cid.shape) - 1
    cell = np.where(on, lat.cid[ij[:, 0].clip(0, hi[0]), ij[:, 1].clip(0, hi[1])], 0)
    state = np.where(on, cell * n + h, 0)
    succ = np.full((len(pose), 3), -1)
    succ[:, FORWARD] = lat.fwd[state]
    succ[:, LEFT] = cell * n + (h + 1) % n
    succ[:, RIGHT] = cell * n + (h - 1) % n
    masks = np.zeros((len(goals), len(pose)), np.uint8)
    hops = np.full(masks.shape, 65535, np.uint16)
    for k, g in enumerate(goals):
        v = lat.values(pose[g], cfg.drive_goal_m, cfg.drive_goal_deg).ravel()
        q = np.where(succ >= 0, v[succ.clip(0)], np.inf)
        here = np.where(on, v[state], np.inf)
        ok = np.isfinite(here) & (here > 0)
        hit = (q <= q.min(1, keepdims=True) + 1e-6) & np.isfinite(q) & ok[:, None]
        masks[k] = bit_mask(hit)
        hops[k] = np.where(ok, np.minimum(np.round(here), 65534), 65535)
    return masks, hops


def every_start(cat_segment: np.ndarray, action: np.ndarray, keep: np.ndarray, T: int):
    """(S,) frames s of the ``keep`` segments whose s .. s + T - 1 lie in one segment and
    each have an action (a segment's last frame has none): windows at every offset, unlike
    the fit's non-overlapping ``datamodule.window_starts``."""
    s = np.arange(len(action) - T + 1)
    ok = (cat_segment[s + T - 1] == cat_segment[s]) & (action[s + T - 1] >= 0)
    return s[ok & np.isin(cat_segment[s], keep)]


def sample(
    rng: np.random.Generator,
    masks: np.ndarray,
    hops: np.ndarray,
    goals: np.ndarray,
    starts: np.ndarray,
    T: int,
    n: int,
    max_hops: int,
    keep: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n windows of T frames from ``starts``, each toward a goal row of ``goals``, drawn
    uniformly among those whose last step has a label at most ``max_hops`` actions from the
    goal (each kept with chance ``keep[its actions to the goal]`` where given) -> (n,) goal
    rows, (n, T) frames, (n, T) masks (0 where a step has no label or is farther than
    ``max_hops``)."""
    got_g, got_s = [], []
    need = n
    while need > 0:
        g, s = rng.choice(goals, 4 * need), rng.choice(starts, 4 * need)
        last = s + T - 1
        ok = (masks[g, last] > 0) & (hops[g, last] <= max_hops)
        if keep is not None:
            ok &= rng.random(len(g)) < keep[np.minimum(hops[g, last], max_hops)]
        got_g.append(g[ok][:need])
        got_s.append(s[ok][:need])
        need -= len(got_g[-1])
    g, s = np.concatenate(got_g), np.concatenate(got_s)
    f = s[:, None] + np.arange(T)
    m = np.where(hops[g[:, None], f] <= max_hops, masks[g[:, None], f], 0)
    return g, f, m


def set_loss(logits: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """logits: (B, T, 4), mask: (B, T) bit masks (0: no label) -> -log P(an optimal action),
    mean over the labelled steps."""
    bits = ((mask[..., None] >> torch.arange(3)) & 1).bool()  # (B, T, 3)
    logp = F.log_softmax(logits, -1)[..., :3].masked_fill(~bits, -torch.inf)
    lab = mask > 0
    return -torch.logsumexp(logp[lab], -1).mean()


class WideNet(nn.Module):
    """[x, g, g - x] (``diff`` False: [x, g]) -> two ELU layers of ``width`` -> 4 logits: the
    capacity check on features, and (``width=512, diff=False`` on map poses) the positive
    control."""

    def __init__(self, dim: int, width: int = 1024, diff: bool = True) -> None:
        super().__init__()
        self.diff = diff
        self.net = nn.Sequential(
            nn.Linear((3 if diff else 2) * dim, width),
            nn.ELU(),
            nn.Linear(width, width),
            nn.ELU(),
            nn.Linear(width, 4),
        )

    def forward(self, x: torch.Tensor, g: torch.Tensor) -> torch.Tensor:
        """x, g: (..., D) -> (..., 4)."""
        return self.net(torch.cat([x, g, g - x] if self.diff else [x, g], -1))


def main() -> None:
    ap = parser()
    ap.add_argument("--out", type=Path, required=True)
    arms = ("phi", "lstm", "no-goal", "no-goal-wide", "map", "phi-wide", "emb-wide")
    ap.add_argument("--arm", choices=arms, default="phi")
    ap.add_argument("--labels", choices=("map", "graph"), default="map")
    ap.add_argument("--goals", type=int, default=3000)
    ap.add_argument(
        "--horizons",
        choices=("natural", "uniform"),
        default="natural",
        help="train on pairs as drawn, or as many at each number of actions to the goal",
    )
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--batch", type=int, default=512)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--max-hops", type=int, default=60, help="longest path trained on (actions)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    system, dm = load(args)
    cfg = NavConfig()
    agent = make_nav_agent(system, args.checkpoint, cfg)
    graph, cat = agent.memory, dm.cat
    folder = data_folder(args.checkpoint, cfg)
    phi, emb = node_features(system, args.checkpoint, folder, cat, need_phi=True)
    seg = cat.segment
    train_f = np.flatnonzero(np.isin(seg, dm.train_seg) & (cat.action >= 0))
    val_f = np.flatnonzero(np.isin(seg, dm.val_seg) & (cat.action >= 0))
    n_val = max(args.goals // 5, 1)
    goals = np.concatenate([rng.choice(train_f, args.goals), rng.choice(val_f, n_val)])
    t0 = time.time()
    cache = args.out / f"labels-{args.labels}-g{args.goals}-s{args.seed}.npz"
    if cache.is_file():
        with np.load(cache) as z:
            masks, hops = z["masks"], z["hops"]
    else:
        if args.labels == "graph":
            masks, hops = graph_labels(graph, goals)
        else:
            masks, hops = lattice_labels(agent, goals, cfg)
        np.savez(cache, masks=masks, hops=hops)
    print(f"labels for {len(goals)} goals over {len(seg)} frames in {time.time() - t0:.0f} s")
    finite = hops[(hops < 65535) & (hops > 0)]
    print("actions on the path, quantiles 10/50/90 %:", np.percentile(finite, [10, 50, 90]))
    g_train, g_val = np.arange(args.goals), np.arange(args.goals, len(goals))

    T = system.cfg.window if args.arm == "lstm" else 1
    train_s = every_start(seg, cat.action, dm.train_seg, T)
    val_s = every_start(seg, cat.action, dm.val_seg, T)
    if args.arm == "map":
        pose = agent.map_pose  # the stack's pose graph: learned, no recorded pose
        feats = np.concatenate([pose[:, :2], np.cos(pose[:, 2:]), np.sin(pose[:, 2:])], 1)
        x_all = torch.from_numpy(feats.astype(np.float32))  # (F, 4): x, y, cos, sin
        net: nn.Module = WideNet(4, width=512, diff=False)
    else:
        x_all = torch.from_numpy(emb if args.arm == "emb-wide" else phi)
        net = {"phi": MLPPolicy, "no-goal": MLPPolicy, "lstm": Policy}.get(args.arm, WideNet)(
            x_all.shape[1]
        )

    def logits(f: np.ndarray, g: np.ndarray) -> torch.Tensor:
        """f: (B, T) frames, g: (B,) goal rows -> (B, T, 4)."""
        x, goal = x_all[f], x_all[goals[g]]
        if args.arm.startswith("no-goal"):
            goal = torch.zeros_like(goal)
        if isinstance(net, WideNet):  # no sequence, no previous action
            return net(x, goal[:, None].expand_as(x))
        return net(x, goal, torch.full(f.shape, -1))[0]

    keep = None
    if args.horizons == "uniform":  # about as many pairs at each distance, up to max_hops
        g, f, _ = sample(
            np.random.default_rng(1), masks, hops, g_train, train_s, T, 10**5, args.max_hops
        )
        count = np.bincount(hops[g, f[:, -1]], minlength=args.max_hops + 1)[1:]
        ref = max(float(np.percentile(count, 10)), 1.0)  # the rarest tenth of distances
        keep = np.r_[0.0, np.minimum(1.0, ref / np.maximum(count, 1))]
    opt = torch.optim.Adam(net.parameters(), lr=args.lr)
    t0 = time.time()
    batch = max(args.batch // T, 1)
    for step in range(args.steps):
        g, f, m = sample(rng, masks, hops, g_train, train_s, T, batch, args.max_hops, keep)
        loss = set_loss(logits(f, g), torch.from_numpy(m.astype(np.int64)))
        opt.zero_grad()
        loss.backward()
        opt.step()
        if (step + 1) % max(args.steps // 10, 1) == 0:
            print(f"step {step + 1}: loss {loss.item():.3f} ({time.time() - t0:.0f} s)")

    # held out: validation-segment frames toward validation goals
    vrng = np.random.default_rng(12345)
    g, f, m = sample(vrng, masks, hops, g_val, val_s, T, 50000 // T, args.max_hops)
    with torch.no_grad():
        pred = logits(f, g)[..., :3].argmax(-1).numpy()
    lab = m > 0
    right = ((m >> pred) & 1)[lab]
    c, m = hops[g[:, None], f][lab], m[lab]
    print(f"arm {args.arm}: held-out accuracy {right.mean():.3f} on {len(c)} steps")
    print("actions to goal  steps  accuracy  optimal actions per step")
    for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
        sel = (c > lo) & (c <= hi)
        if sel.any():
            width = np.unpackbits(m[sel, None], axis=1).sum(1).mean()
            print(f"({lo:3d}, {hi:3d}]  {sel.sum():7d}  {right[sel].mean():.3f}     {width:.2f}")
    name = f"net-{args.labels}-{args.arm}-{args.horizons}-{args.steps}.pt"
    torch.save({"arm": args.arm, "dim": x_all.shape[1], "state": net.state_dict()}, args.out / name)
    print(f"wrote {args.out / name} (closed loop: scripts/probes/policy_graph_loop.py)")
    if args.arm in ("phi", "lstm"):
        net_name = "lstm" if args.arm == "lstm" else "mlp"
        write_checkpoint(args.checkpoint, net, net_name, args.out / f"policy-{args.arm}.ckpt")


def write_checkpoint(source: Path, net: nn.Module, net_name: str, path: Path) -> None:
    """``source`` with its policy replaced by ``net`` (``policy_net``, prev_action=none)."""
    ckpt = torch.load(source, map_location="cpu", weights_only=False)
    sd = {k: v for k, v in ckpt["state_dict"].items() if not k.startswith("policy.")}
    sd.update({f"policy.{k}": v for k, v in net.state_dict().items()})
    ckpt["state_dict"] = sd
    ckpt["hyper_parameters"]["cfg"].update(policy_net=net_name, prev_action="none")
    ckpt.pop("optimizer_states", None)
    torch.save(ckpt, path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
