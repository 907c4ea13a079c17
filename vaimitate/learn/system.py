"""The LightningModule: one shared step for train and val, the loss as named weighted terms.

Per batch of B windows of T transitions (eq. 11, plus the policy's action cross-entropy):

    loss = β L_F + (1 − β) L_I + η L_C + action_weight · L_action [+ next_goal_weight · L_next]

(L_next: the policy's cross-entropy with every step's next frame as its goal; off by default)
(L_action weights a step h actions from its goal by h^(−horizon_power), mean 1; 0 by default)

where L_F is the forward loss named by ``cfg.loss`` (``FORWARD_LOSSES``). The Inverse baseline
learns no forward model and no policy: its loss is L_I alone. Validation also fits the stop
threshold (learn/stop_pairs.py, learn/threshold.py) and keeps it in the ``stop_threshold``
buffer, so every checkpoint carries it. What an agent calls is in learn/inference.py.
"""

from __future__ import annotations

from typing import Any

import lightning as L
import torch
from lightning.pytorch.utilities import rank_zero_warn
from torch import Tensor

from vaimitate.config import FitConfig, from_dict, to_dict
from vaimitate.data.batch import Window
from vaimitate.learn import losses
from vaimitate.learn.goal_use import GoalUse, horizon_weights, window_horizons
from vaimitate.learn.homing import homing_actions
from vaimitate.learn.inference import Inference
from vaimitate.learn.objective import FORWARD_LOSSES, Terms, weighted_sum
from vaimitate.learn.odometry import env_steps
from vaimitate.learn.outputs import PROG_BAR, StepOutput, stage_metrics
from vaimitate.learn.stop_pairs import StopPairs
from vaimitate.learn.variants import MODELS, check_fit_config
from vaimitate.models import (
    N_ACTIONS,
    POLICIES,
    InverseModel,
    LSTMState,
    carried_state,
    init_weights,
)


class VARSystem(Inference, L.LightningModule):
    """View-action representation learning: state model + inverse model + policy.

    cfg: the fit config (or its ``to_dict`` form, as a checkpoint stores it); env: the simulator
    settings the data came from; data_fingerprint: an id of the dataset. All three are saved as
    hyperparameters, so ``VARSystem.load_from_checkpoint(path)`` alone rebuilds the system.
    What an agent calls (encode, at_goal, act, ...) is the ``Inference`` mixin's
    (learn/inference.py).
    """

    def __init__(
        self,
        cfg: FitConfig | dict[str, Any],
        env: dict[str, Any] | None = None,
        data_fingerprint: str | None = None,
    ) -> None:
        super().__init__()
        cfg = cfg if isinstance(cfg, FitConfig) else from_dict(FitConfig, cfg)
        check_fit_config(cfg)
        self.save_hyperparameters(
            {"cfg": to_dict(cfg), "env": env, "data_fingerprint": data_fingerprint}
        )
        self.cfg, self.env, self.data_fingerprint = cfg, env, data_fingerprint
        variant = MODELS[cfg.model]
        # Weights depend on cfg.seed only, whatever the global RNG did before.
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(cfg.seed)
            self.state_model = variant.build(cfg)
            self.inverse = InverseModel(cfg.dim)
            self.policy = POLICIES[cfg.policy_net](cfg.dim) if variant.has_policy else None
            init_weights(self)  # see vaimitate.models.state_net: the default init stalls learning
        self.generator = torch.Generator().manual_seed(cfg.seed)
        # its own stream, so prev_action=dropout leaves the triplet draws as they were
        self.prev_generator = torch.Generator().manual_seed(cfg.seed + 7919)
        self.goal_use = GoalUse(cfg.window)
        self.goal_use_figures: dict[str, Any] = {}
        # Stop when unit_distance(φ, φ_goal) < stop_threshold; NaN until validation fits it.
        self.register_buffer("stop_threshold", torch.tensor(float("nan")))
        self.train_metrics = stage_metrics(variant.has_policy)
        self.val_metrics = stage_metrics(variant.has_policy)
        self._stop_pairs = StopPairs(cfg, env)
        self._carry: LSTMState | None = None  # policy_state=carry: the last batch's final state

    # ---- the objective ------------------------------------------------------------------------

    def _prev_input(self, prev_action: Tensor) -> Tensor:
        """prev_action: (B, T) int64 -> what the policy is fed (−1 = none) under cfg.prev_action.

        dropout zeroes a step's previous action only in training; at validation and test the
        policy sees it, as it will in a trial.
        """
        if self.cfg.prev_action == "none":
            return torch.full_like(prev_action, -1)
        if self.cfg.prev_action == "dropout" and self.training:
            drop = torch.rand(prev_action.shape, generator=self.prev_generator)
            drop = drop.to(prev_action.device) < self.cfg.prev_dropout
            return prev_action.masked_fill(drop, -1)
        return prev_action

    def compute_losses(self, batch: Window, state: LSTMState | None = None) -> StepOutput:
        """The loss terms of one batch, without logging (the tests call it directly).

        state: the policy's initial LSTM state, (h, c) each (1, B, D), or None for zeros."""
        cfg = self.cfg
        b, t1 = batch.obs.shape[:2]
        t = t1 - 1
        frames = torch.cat([batch.obs.flatten(0, 1), batch.goal])  # (B*(T+1) + B, 1, 42, 42)
        trunk = self._trunk(frames)  # (B*(T+2), 32, 11, 11) ours | (B*(T+2), D) conventional
        # One batched head gives all four predictions per frame and φ (ours: the no-op one).
        phi_all, preds_all = self.state_model.features(trunk)  # (B*(T+2), D), (B*(T+2), 4, D)
        phi = phi_all[: b * t1].unflatten(0, (b, t1))  # (B, T+1, D)
        phi_goal = phi_all[b * t1 :]  # (B, D)
        target = phi[:, 1:].flatten(0, 1)  # (B*T, D) φ(s_{t+1})
        if cfg.detach_target:
            target = target.detach()
        action = batch.action.flatten()  # (B*T,)
        inverse_logits = self.inverse(phi[:, :-1], phi[:, 1:]).flatten(0, 1)  # (B*T, 4)
        inverse = losses.inverse_ce(inverse_logits, action)
        if preds_all is None or self.policy is None:  # the Inverse baseline
            only = {"inverse": inverse}
            return StepOutput(inverse, only, phi, action, inverse_logits, None, None)

        preds = preds_all[: b * t1].unflatten(0, (b, t1))[:, :-1].flatten(0, 1)  # (B*T, 4, D)
        rows = torch.arange(b * t, device=action.device)
        pred = preds[rows, action]  # (B*T, D) φ̄(s_{t+1}) = f(s_t, a_t)
        others = (action[:, None] + torch.arange(1, N_ACTIONS, device=action.device)) % N_ACTIONS
        negatives = preds[rows[:, None], others]  # (B*T, 3, D) f(s_t, a) for the other actions
        parts = FORWARD_LOSSES[cfg.loss](pred, target, negatives, cfg, self.generator)

        prev = self._prev_input(batch.prev_action)
        policy_logits, policy_state = self.policy(phi[:, :-1], phi_goal, prev, state)
        policy_logits = policy_logits.flatten(0, 1)
        trunk_t = trunk[: b * t1].unflatten(0, (b, t1))[:, :-1].flatten(0, 1)  # (B*T, ...)
        soft = self.state_model.head(trunk_t, policy_logits.softmax(-1))  # (B*T, D)

        weight = self._weights(b, t, action)  # None unless horizon_power > 0
        terms: Terms = {
            "forward": (weighted_sum(parts), cfg.beta),
            "inverse": (inverse, 1.0 - cfg.beta),
            "consistency": (losses.consistency(soft, target, cfg.consistency_units), cfg.eta),
            "action": (
                losses.action_ce(policy_logits, self._policy_target(batch), weight),
                cfg.action_weight,
            ),
        }
        if cfg.next_goal_weight > 0:  # every step's goal its next frame: h = 1 throughout
            next_logits, _ = self.policy(phi[:, :-1], phi[:, 1:], prev)  # (B, T, 4)
            next_ce = losses.action_ce(next_logits.flatten(0, 1), action)
            terms["next_goal"] = (next_ce, cfg.next_goal_weight)
        loss = weighted_sum(terms)
        named = {name: v for name, (v, _) in terms.items()}
        named.update({f"forward_{name}": v for name, (v, _) in parts.items()})
        dist = losses.squared_distance(preds, target[:, None]).detach()  # (B*T, 4)
        return StepOutput(
            loss, named, phi, action, inverse_logits, policy_logits, dist, policy_state
        )

    def _weights(self, b: int, t: int, like: Tensor) -> Tensor | None:
        """(B*T,) the action term's horizon weights (horizon_power > 0) on ``like``'s device,
        or None: all alike."""
        if not self.cfg.horizon_power:
            return None
        return horizon_weights(b, t, self.cfg.horizon_power, like.device).flatten()

    def _policy_target(self, batch: Window) -> Tensor:
        """(B*T,) what the policy's cross-entropy learns: the recorded actions, or the homing
        moves toward the goal (policy_target=odometry, learn/homing.py)."""
        if self.cfg.policy_target == "odometry":
            return homing_actions(batch.action, *env_steps(self.env)).flatten()
        return batch.action.flatten()

    def _step(self, batch: Window, stage: str) -> Tensor:
        """Shared by train and val: losses, then every term and metric logged as ``stage/name``."""
        train = stage == "train"
        carry = train and self.cfg.policy_state == "carry"
        out = self.compute_losses(batch, carried_state(self._carry, batch.cont) if carry else None)
        if carry and out.policy_state is not None:
            # truncated BPTT: the next window of each lane starts where this one ended
            self._carry = tuple(x.detach() for x in out.policy_state)
        # Train logs per step (the Trainer's log_every_n_steps thins it), val per epoch, so the
        # logger sees exactly ``train/loss`` and ``val/loss`` (no ``_step``/``_epoch`` suffixes).
        kw: dict[str, Any] = {"on_step": train, "on_epoch": not train, "batch_size": len(batch.obs)}
        self.log(f"{stage}/loss", out.loss, prog_bar=True, sync_dist=not train, **kw)
        if train and self.global_step % self.cfg.log_every != 0:
            # the logger only writes every log_every steps: skipping the metric updates in
            # between saves ~8 ms of a ~190 ms CPU step (bench/bench_fit.py)
            return out.loss
        for name, value in out.terms.items():
            self.log(f"{stage}/{name}", value, prog_bar=name in PROG_BAR, sync_dist=not train, **kw)
        metrics = self.train_metrics if train else self.val_metrics
        metrics["inverse_acc"](out.inverse_logits.detach(), out.action)
        metrics["feature_norm"](out.phi.detach().float().norm(dim=-1).flatten())
        if out.policy_logits is not None and out.forward_dist is not None:
            metrics["policy_acc"](out.policy_logits.detach(), out.action)
            metrics["forward_top1"](-out.forward_dist, out.action)
        for name, metric in metrics.items():
            self.log(f"{stage}/{name}", metric, prog_bar=name in PROG_BAR, **kw)
        if not train and out.policy_logits is not None:
            b, t = batch.action.shape
            horizon = window_horizons(b, t, out.action.device).flatten()
            prev = batch.prev_action.flatten()
            self.goal_use.update(out.policy_logits, out.action, prev, horizon)
            # how often the policy takes the move toward the goal (learn/homing.py), whatever
            # it was trained on: copying the previous action does not score here
            homing = homing_actions(batch.action, *env_steps(self.env)).flatten()
            hit = (out.policy_logits.detach().argmax(-1) == homing).float().mean()
            self.log("val/policy_acc_homing", hit, sync_dist=True, **kw)
        if not train:
            self._stop_pairs.add(out.phi, batch.pose, batch.action)
        return out.loss

    def on_train_epoch_start(self) -> None:
        self._carry = None  # lanes are dealt anew every epoch

    def training_step(self, batch: Window, batch_idx: int) -> Tensor:
        return self._step(batch, "train")

    def on_train_epoch_end(self) -> None:
        for metric in self.train_metrics.values():
            metric.reset()  # logged per step only, so nobody else resets them

    def validation_step(self, batch: Window, batch_idx: int) -> None:
        self._step(batch, "val")

    def configure_optimizers(self) -> torch.optim.Optimizer:
        # Gradient clipping (cfg.grad_clip) is the Trainer's job (gradient_clip_val).
        return torch.optim.Adam(self.parameters(), lr=self.cfg.lr)

    # ---- the stop threshold -------------------------------------------------------------------

    def on_validation_epoch_start(self) -> None:
        self._stop_pairs.reset()
        self.goal_use.reset()

    def _log_goal_use(self) -> None:
        """Switch-step accuracy/NLL as val/ metrics; the by-horizon list kept for summary.json."""
        if self.policy is None:
            return

        def reduce_sum(x: Tensor) -> Tensor:
            return self.trainer.strategy.reduce(x.to(self.device), reduce_op="sum").cpu()

        figures = self.goal_use.compute(reduce_sum if self.trainer.world_size > 1 else None)
        self.goal_use_figures = figures
        for name in ("policy_acc_switch", "policy_nll_switch"):
            self.log(f"val/{name}", float(figures[name]), sync_dist=True)

    def on_validation_epoch_end(self) -> None:
        self._log_goal_use()
        found, counts = self._stop_pairs.cut(self.all_gather, self.trainer.world_size, self.device)
        if found is None:
            rank_zero_warn(f"no stop threshold fitted, no near or no far val pairs: {counts}")
            return
        if not self.trainer.sanity_checking:
            self.stop_threshold.fill_(found.threshold)
        # Every rank holds the same values; sync_dist only quiets Lightning's DDP warning.
        for name, value in found._asdict().items():
            self.log(f"val/{name}", value, sync_dist=True)

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["triplet_generator"] = self.generator.get_state()
        checkpoint["prev_generator"] = self.prev_generator.get_state()

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        if "triplet_generator" in checkpoint:
            self.generator.set_state(checkpoint["triplet_generator"])
        if "prev_generator" in checkpoint:
            self.prev_generator.set_state(checkpoint["prev_generator"])

    def setup(self, stage: str) -> None:
        # Different triplet draws on each DDP rank; rank 0 keeps the single-process stream.
        if self.global_rank > 0:
            self.generator.manual_seed(self.cfg.seed + self.global_rank)
            self.prev_generator.manual_seed(self.cfg.seed + 7919 + self.global_rank)
