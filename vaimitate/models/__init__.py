"""Plain ``nn.Module`` components: state networks, the inverse model and the policy.

Both forward models (``ViewActionNet``, ``ConventionalForward``) share one small interface, so the
LightningModule treats them alike:

- ``trunk(obs (N, 1, 42, 42) float) -> trunk``: the action-independent part, once per frame
  (conv1-conv2 maps for ours, φ itself for the conventional model);
- ``head(trunk, action_vec (N, 4)) -> (N, D)``: f(s, a) for a one-hot or a soft action;
- ``predict_all(trunk) -> (N, 4, D)``: f(s, e_i) for the four one-hots in one batched call;
- ``features(trunk) -> (φ (N, D), predictions (N, 4, D))``;
- ``phi(trunk) -> (N, D)`` and ``encode(obs) -> (N, D)``: φ(s).

``ConventionalEncoder`` (the Inverse baseline) has ``trunk``, ``phi``, ``features`` (predictions
None) and ``encode``. Pixels become floats only in ``frames_to_float``.
"""

from vaimitate.models.inverse import InverseModel
from vaimitate.models.policy import (
    POLICIES,
    LSTMState,
    MLPPolicy,
    Policy,
    carried_state,
    prev_action_one_hot,
)
from vaimitate.models.state_net import (
    FUSIONS,
    N_ACTIONS,
    ActionModule,
    ConcatFusion,
    GatedFusion,
    ViewActionNet,
    frames_to_float,
    init_weights,
    make_fusion,
)
from vaimitate.models.zsi import ConventionalEncoder, ConventionalForward

__all__ = [
    "FUSIONS",
    "N_ACTIONS",
    "ActionModule",
    "ConcatFusion",
    "ConventionalEncoder",
    "ConventionalForward",
    "GatedFusion",
    "InverseModel",
    "LSTMState",
    "carried_state",
    "MLPPolicy",
    "POLICIES",
    "Policy",
    "ViewActionNet",
    "frames_to_float",
    "init_weights",
    "make_fusion",
    "prev_action_one_hot",
]
