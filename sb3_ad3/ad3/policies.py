"""Networks of AD3: the TD3 actor and twin critics, plus the weight head lambda(s) of eqs. 5-9."""

from collections.abc import Sequence
from typing import Any, ClassVar, Literal

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import (
    BaseFeaturesExtractor,
    CombinedExtractor,
    FlattenExtractor,
    NatureCNN,
    create_mlp,
)
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

WeightSquash = Literal["clip", "sigmoid"]
WeightType = Literal["state", "scalar"]


class ClipWithInwardGradient(th.autograd.Function):
    """Clip to [0, 1] in the forward pass; in the backward pass, let through every gradient
    that would move the value back into [0, 1] and block those that push it further out.

    The lambda loss (eq. 7) is linear in lambda, so its optimum is always at a bound. With a
    plain ``clamp`` the gradient is exactly zero once the raw output leaves [0, 1], and lambda
    freezes there forever. Here the forward value is the paper's clipping, unchanged; a state's
    own outward gradient is blocked (other states and the optimizer's momentum can still move its
    raw output further, since the head's parameters are shared), and as soon as the sign of
    eq. 8 flips, the inward gradient passes and moves lambda back.

    This backward pass is our departure from the paper, which clips and says nothing of the gradient at the bounds
    (the forward value is the paper's). ``weight_squash="sigmoid"`` is the smooth alternative.
    """

    @staticmethod
    def forward(ctx: Any, raw: th.Tensor) -> th.Tensor:
        ctx.save_for_backward(raw)
        return raw.clamp(0.0, 1.0)

    @staticmethod
    def backward(ctx: Any, grad_output: th.Tensor) -> th.Tensor:
        (raw,) = ctx.saved_tensors
        # A gradient step moves raw by -lr * grad: below 0 only a negative gradient (raising raw)
        # passes, above 1 only a positive one (lowering raw).
        blocked = ((raw < 0.0) & (grad_output > 0.0)) | ((raw > 1.0) & (grad_output < 0.0))
        return grad_output.masked_fill(blocked, 0.0)


def squash_weight(raw: th.Tensor, squash: WeightSquash) -> th.Tensor:
    """Map the head's raw output to lambda in [0, 1] (Appendix, "Network architecture")."""
    if squash == "clip":
        return ClipWithInwardGradient.apply(raw)
    return th.sigmoid(raw)


class WeightNetwork(BasePolicy):
    """
    The weight factor lambda of the combined value (eq. 9):
    Q_hat(s, a) = (1 - lambda(s)) Q1(s, a) + lambda(s) Q2(s, a).

    Built like the actor (Appendix): features, an MLP with ``net_arch`` hidden layers, one
    output, then lambda in [0, 1] by clipping (``squash="clip"``, the paper's form, with a
    gradient that can bring lambda back from a bound) or by a sigmoid (``squash="sigmoid"``).
    ``weight_type="scalar"`` is the paper's other form: one lambda for all states.

    The last layer starts near zero with its bias at ``weight_init`` (through the inverse
    sigmoid for ``"sigmoid"``), so lambda starts mid-range in every state instead of wherever
    PyTorch's default initialisation puts it (near a bound for many states).

    :param observation_space: Observation space
    :param action_space: Action space
    :param net_arch: Hidden layers of the weight head (ignored for ``weight_type="scalar"``)
    :param features_extractor: Network to extract features
    :param features_dim: Number of features
    :param activation_fn: Activation function
    :param normalize_images: Whether to divide images by 255
    :param weight_type: ``"state"`` for lambda(s), ``"scalar"`` for a single lambda
    :param squash: ``"clip"`` or ``"sigmoid"``
    :param weight_init: initial value of lambda, in (0, 1)
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        net_arch: list[int],
        features_extractor: nn.Module,
        features_dim: int,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
        weight_type: WeightType = "state",
        squash: WeightSquash = "clip",
        weight_init: float = 0.5,
    ):
        super().__init__(
            observation_space,
            action_space,
            features_extractor=features_extractor,
            normalize_images=normalize_images,
        )
        if weight_type not in ("state", "scalar"):
            raise ValueError(f"weight_type must be 'state' or 'scalar', got {weight_type!r}")
        if squash not in ("clip", "sigmoid"):
            raise ValueError(f"weight_squash must be 'clip' or 'sigmoid', got {squash!r}")
        if not 0.0 < weight_init < 1.0:
            raise ValueError(f"weight_init must lie in (0, 1), got {weight_init}")
        self.net_arch = net_arch
        self.features_dim = features_dim
        self.activation_fn = activation_fn
        self.weight_type = weight_type
        self.squash = squash
        self.weight_init = weight_init

        init_raw = weight_init if squash == "clip" else float(th.logit(th.tensor(weight_init)))
        if weight_type == "scalar":
            self.raw_weight = nn.Parameter(th.full((1, 1), init_raw))
        else:
            self.net = nn.Sequential(*create_mlp(features_dim, 1, net_arch, activation_fn))
            last = self.net[-1]
            assert isinstance(last, nn.Linear)
            with th.no_grad():
                last.weight.mul_(0.01)
                last.bias.fill_(init_raw)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            dict(
                net_arch=self.net_arch,
                features_dim=self.features_dim,
                activation_fn=self.activation_fn,
                features_extractor=self.features_extractor,
                weight_type=self.weight_type,
                squash=self.squash,
                weight_init=self.weight_init,
            )
        )
        return data

    def forward(self, obs: PyTorchObs) -> th.Tensor:
        """lambda(s), shape (batch, 1), in [0, 1]."""
        if self.weight_type == "scalar":
            batch = obs.shape[0] if isinstance(obs, th.Tensor) else next(iter(obs.values())).shape[0]
            return squash_weight(self.raw_weight, self.squash).expand(batch, 1)
        features = self.extract_features(obs, self.features_extractor)
        return squash_weight(self.net(features), self.squash)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self(observation)


class AD3Policy(TD3Policy):
    """
    Policy of AD3: TD3's policy (SB3's ``TD3Policy``: the actor mu(s) and its target, SB3's ``Actor``; two
    independent critics Q1, Q2 and their targets, SB3's ``ContinuousCritic``), plus the weight head lambda(s)
    with its target (``WeightNetwork``).

    :param observation_space: Observation space
    :param action_space: Action space
    :param lr_schedule: Learning rate schedule of the actor and the critics
    :param net_arch: Hidden layers of the actor and critics (list, or dict with ``pi`` and ``qf``)
    :param activation_fn: Activation function
    :param features_extractor_class: Features extractor to use
    :param features_extractor_kwargs: Keyword arguments to pass to the features extractor
    :param normalize_images: Whether to divide images by 255
    :param optimizer_class: Optimizer of every network, SB3's ``torch.optim.Adam`` by default (what TD3 gets)
    :param optimizer_kwargs: Extra optimizer arguments, as TD3's (e.g. ``dict(fused=True)``, measured in
        ``docs/speed.md``)
    :param n_critics: Number of critics, 2 for AD3
    :param share_features_extractor: Whether actor and critics share the features extractor
    :param weight_net_arch: Hidden layers of the weight head; ``None`` uses the actor's
    :param weight_type: ``"state"`` for lambda(s) (the paper's experiments), ``"scalar"``
    :param weight_squash: ``"clip"`` (the paper's clipping) or ``"sigmoid"``
    :param weight_init: initial lambda
    """

    #: the networks beyond TD3Policy's actor and critics (:func:`sb3_ad3.common.checks.check_family`)
    extra_networks: ClassVar[tuple[str, ...]] = ("weight",)
    weight: WeightNetwork
    weight_target: WeightNetwork

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        n_critics: int = 2,
        share_features_extractor: bool = False,
        weight_net_arch: Sequence[int] | None = (64, 64),
        weight_type: WeightType = "state",
        weight_squash: WeightSquash = "clip",
        weight_init: float = 0.5,
    ):
        if n_critics != 2:
            raise ValueError(f"AD3 combines exactly two critics (eq. 9), got n_critics={n_critics}")
        self.weight_net_arch = weight_net_arch
        self.weight_type = weight_type
        self.weight_squash = weight_squash
        self.weight_init = weight_init
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch=net_arch,
            activation_fn=activation_fn,
            features_extractor_class=features_extractor_class,
            features_extractor_kwargs=features_extractor_kwargs,
            normalize_images=normalize_images,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            n_critics=n_critics,
            share_features_extractor=share_features_extractor,
        )

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        self.weight = self.make_weight()
        self.weight_target = self.make_weight()
        self.weight_target.load_state_dict(self.weight.state_dict())
        # AD3 sets LR_lambda from its own schedule
        self.weight.optimizer = self.optimizer_class(  # type: ignore[call-arg]  # torch's Optimizer base takes no lr
            self.weight.parameters(),
            lr=lr_schedule(1),
            **self.optimizer_kwargs,
        )
        self.weight_target.set_training_mode(False)

    def make_weight(self) -> WeightNetwork:
        kwargs = self._update_features_extractor(self.net_args.copy(), None)
        if self.weight_net_arch is not None:
            kwargs["net_arch"] = list(self.weight_net_arch)
        return WeightNetwork(
            **kwargs, weight_type=self.weight_type, squash=self.weight_squash, weight_init=self.weight_init
        ).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            dict(
                weight_net_arch=self.weight_net_arch,
                weight_type=self.weight_type,
                weight_squash=self.weight_squash,
                weight_init=self.weight_init,
            )
        )
        return data

    def set_training_mode(self, mode: bool) -> None:
        super().set_training_mode(mode)
        self.weight.set_training_mode(mode)


MlpPolicy = AD3Policy


class CnnPolicy(AD3Policy):
    """AD3 policy for image observations (NatureCNN features). Parameters as ``AD3Policy``."""

    def __init__(self, *args: Any, features_extractor_class: type[BaseFeaturesExtractor] = NatureCNN, **kwargs: Any):
        kwargs["features_extractor_class"] = features_extractor_class
        super().__init__(*args, **kwargs)


class MultiInputPolicy(AD3Policy):
    """AD3 policy for Dict observations (CombinedExtractor). Parameters as ``AD3Policy``."""

    def __init__(
        self, *args: Any, features_extractor_class: type[BaseFeaturesExtractor] = CombinedExtractor, **kwargs: Any
    ):
        kwargs["features_extractor_class"] = features_extractor_class
        super().__init__(*args, **kwargs)
