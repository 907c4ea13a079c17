"""`fit`'s configs: the main fit and its reach stage (re-exported by ``vaimitate.config``)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class ReachConfig:
    """`fit`'s last stage: heads on frozen features for the `nav` agent (learn/reach_stage.py).

    Pairs of one segment are labelled by the actions between them (learn/reach.py
    ``reach_pairs``). Its Trainer takes the main fit's precision, accelerator and devices."""

    enabled: bool = True
    """train the reachability head and the local controller after the main fit"""
    steps: int = 4000
    """optimiser steps (batches of pairs)"""
    batch_size: int = 512
    """pairs per batch"""
    lr: float = 1e-3
    """Adam learning rate"""
    hidden: int = 256
    """hidden width of both heads"""
    near: int = 2
    """pairs at most this many actions apart are "the same place" (bin 0)"""
    reach: int = 5
    """... at most this many are "reachable" (bins 0-1)"""
    max_gap: int = 10
    """positives are drawn at gaps 0..max_gap of one segment (bins 0-2)"""
    far_gap: int = 60
    """same-segment pairs at least this far apart are far (bin 3) ..."""
    far_weight: float = 0.2
    """... with this loss weight: a random walk in a small room comes back, so they are not
    sure negatives (other segments' frames are far with weight 1)"""
    controller_gap: int = 4
    """the local controller learns the first movement action toward frames 1..this ahead"""
    encoder: str = "pixels"
    """what the heads read: features (the checkpoint's frozen unit features φ/‖φ‖), pixels
    (a CNN of the same shape trained on the 42×42 grey frames for the gap bins first, SPTM's
    retrieval network; the nav stack then uses its embeddings everywhere; models/reach.py) or
    rgb (the same on the recorded 84×84 RGB frames, one more conv in front; the nav agent then
    sees RGB views) or trunk (pixels, its first two convs started from the checkpoint's state
    network's trunk instead of at random). The default: on dev, 31/50 trials against 15/50 on
    Ours-C-N's φ (README, the nav results)"""
    encoder_steps: int = 6000
    """encoder=pixels, rgb or trunk: optimiser steps of the encoder's training"""
    encoder_batch: int = 256
    """encoder=pixels: pairs per batch"""
    encoder_lr: float = 3e-4
    """encoder=pixels: Adam learning rate"""


@dataclass(frozen=True)
class FitConfig:
    model: str = "ours"
    """ours (view-action forward model), zsi (conventional forward model), inverse (Nair et al.)"""
    fusion: str = "concat"
    """how the action map joins the state map after conv2: concat or gated"""
    loss: str = "ntuple"
    """forward loss: regression (C-R), triplet (C-T) or ntuple (C-N)"""
    dim: int = 256
    """feature size D of phi(s)"""
    window: int = 20
    """transitions per training window; the goal is the window's last frame"""
    goal: str = "last"
    """goal relabelling: last (the window's last frame, as the paper); no other strategy yet"""
    batch_size: int = 16
    """windows per batch"""
    val_fraction: float = 0.1
    """share of segments held out for validation (split by segment, deterministic for a seed)"""
    max_epochs: int = 10
    """training epochs"""
    lr: float = 1e-3
    """Adam learning rate (the paper: 1e-4; with PyTorch's default init every model then stayed at
    the class prior for 10 epochs; not re-measured since the He init and centred input)"""
    grad_clip: float = 40.0
    """gradient-norm clip"""
    beta: float = 0.1
    """weight of the forward loss; the inverse loss gets 1 - beta (eq. 11)"""
    eta: float = 0.1
    """weight of the consistency loss (eq. 10)"""
    action_weight: float = 1.0
    """weight of the policy's action cross-entropy"""
    gamma_t: float = 1.0
    """weight of the triplet term in L_F (C-T)"""
    margin: float = 3e-5
    """triplet margin m"""
    gamma_n: float = 0.001
    """weight of the N-tuple term in L_F (C-N)"""
    consistency_units: str = "mean"
    """L_C's distance: mean (per feature, ‖·‖²/D, as L_FR) or sum (over D: the paper's eq. 10,
    D times stronger, so L_C trains the policy through the forward model)"""
    policy_net: str = "lstm"
    """the policy network: lstm (the paper's) or mlp (memoryless: one view and the goal; an
    LSTM can read the previous action off consecutive views and copy it)"""
    prev_action: str = "keep"
    """the policy's previous-action input: keep, dropout (zeroed with prev_dropout in training;
    kept at test) or none (always zero: no copy shortcut)"""
    prev_dropout: float = 0.5
    """prev_action=dropout: the chance that a training step's previous action is zeroed"""
    goal_horizon: int = 0
    """training goals: 0 = the window's last frame (the paper); K >= window = a frame h ~ U[T, K]
    steps after the window's first frame, so step t sees a goal h - t away (up to K)"""
    policy_target: str = "recorded"
    """what the policy's action cross-entropy is trained on: recorded (the explorer's action,
    the paper's behaviour cloning) or odometry (the first move toward the goal frame by the
    window's integrated actions, learn/homing.py: a goal-directed label at every step; needs
    goal_horizon=0; a positive control for the policy, not the paper's method)"""
    next_goal_weight: float = 0.0
    """weight of a second action cross-entropy of the policy, on every step with that step's
    next frame as its goal (h = 1 at every step: the inverse model's pairs; a zero LSTM state;
    the recorded actions). 0 = off (the paper). On the paper's windows only one step of T has
    its goal next, and the policy reaches 0.72 there against the inverse model's 0.93; trained
    on next-frame goals alone it reaches 0.98 (scripts/probes/policy.py --next-frame)"""
    horizon_power: float = 0.0
    """weight of each step in the policy's action cross-entropy: h^(−horizon_power), h the
    steps to the window's last frame, scaled to mean 1 (learn/goal_use.horizon_weights). 0 =
    every step alike (the paper); 1 gives the last step T/H_T ≈ 5.6 times the mean weight
    (T = 20). Needs goal_horizon=0"""
    policy_state: str = "reset"
    """the policy's LSTM state in training: reset (every window from zeros, T steps at most)
    or carry (truncated BPTT: batches are lanes of each segment's consecutive windows and the
    state, detached, carries from a window to the next; data/lanes.py). Validation always
    resets, so its figures compare across settings"""
    detach_target: bool = False
    """stop gradients through the targets phi(s_t+1) (ICM does not)"""
    stop_pairs: str = "odometry"
    """how validation frame pairs are labelled near/far for the stop threshold: odometry
    (pairs of one window, within stop_m and stop_deg by its integrated actions: no pose read),
    pose (within stop_m and stop_deg by the recorded poses: ground truth of the exploration),
    pose-across (the same, pairs of two windows only, identical views left out) or steps (1
    step apart / 10+ steps apart) (learn/threshold.py)"""
    stop_m: float = 0.5
    """pairs closer than this are near (keep it evaluate's success_m)"""
    stop_deg: float = 45.0
    """... and whose headings differ by less than this (evaluate's success_deg)"""
    stop_rule: str = "far-rate"
    """how the stop threshold is cut from the labelled pairs: far-rate or youden
    (learn/threshold.py)"""
    stop_far_rate: float = 0.01
    """far-rate: the share of far validation pairs allowed under the threshold"""
    seed: int = 0
    """seed for the split, the window order and the weights"""
    num_workers: int = 0
    """DataLoader workers (0 is fastest with frames in RAM on 2 cores)"""
    in_memory: str = "auto"
    """hold greyscale frames in RAM: auto (if they fit), always, never (read shards per window)"""
    precision: str = "32-true"
    """Lightning precision: 32-true or bf16-mixed"""
    log_every: int = 10
    """log metrics every N optimiser steps"""
    limit_train_batches: float = 1.0
    """fraction (or count, if > 1) of training batches per epoch"""
    compile: bool = False
    """torch.compile the loss computation, networks included (on CPU it needs a C compiler;
    bench/bench_fit.py measures it)"""
    reach: ReachConfig = field(default_factory=ReachConfig)
    """the reachability / local-controller stage (for the `nav` agent)"""
