"""Reduced-precision (bfloat16) network passes for the updates, with fp32 master weights.

What runs in bf16 is the matrix products of the hidden layers of the MLPs, forward and
backward. Everything else stays fp32: the master weights, the optimizers' states, the
targets and their Polyak update (eq. 10), the features extractors that have parameters,
the last (output) layer of every network, so that Q values, actions and lambda come out in
fp32, and everything computed from them: the targets y = r + gamma * Q' (eqs. 3, 4), the
losses, the means of eq. 9 and the sign's comparison of two means (eq. 8).

Two mechanisms:

- :class:`LowPrecisionCasts` (AD3, UAD3): the bf16 copy of each weight is made once and
  reused by every pass until the update changes that network (the update says when, with
  :meth:`LowPrecisionCasts.forget`); gradients flow back through the cast to the fp32 master weights.
  ``torch.autocast`` would cast every weight again in every pass, and its own cache is not
  safe here: it is not told when an optimizer step changes a weight in place, and would
  keep serving the old copy until the autocast region ends.
- :class:`AutocastTrainMixin` (SB3's own updates: UDDPG): the host's ``train()`` runs under
  ``torch.autocast`` with its cache off, for the reason above.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from typing import Any, Literal, cast

import torch as th
from torch import nn
from torch.nn import functional as F

from sb3_ad3.common.checks import warn_user

Precision = Literal["fp32", "bf16"]
PRECISIONS: tuple[str, ...] = ("fp32", "bf16")

_warned_devices: set[str] = set()


def check_precision(precision: Any) -> None:
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")


def has_fast_bf16(device: th.device) -> bool:
    """Whether ``device`` multiplies bf16 matrices natively (CUDA with bf16; a CPU with AMX or
    AVX512-BF16). Elsewhere torch emulates bf16, which is slower than fp32."""
    if device.type == "cuda":
        return th.cuda.is_available() and th.cuda.is_bf16_supported()
    if device.type == "cpu":
        cpu = getattr(th, "cpu", None)
        checks = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")
        return any(callable(getattr(cpu, name, None)) and getattr(cpu, name)() for name in checks)
    return False


def resolve_dtype(precision: Precision, device: th.device) -> th.dtype | None:
    """The dtype of the network passes: ``None`` for fp32, ``torch.bfloat16`` for ``"bf16"``.

    Where bf16 is not native, warns once per device type and returns ``None`` (fp32)."""
    check_precision(precision)
    if precision == "fp32":
        return None
    if not has_fast_bf16(device):
        if device.type not in _warned_devices:
            _warned_devices.add(device.type)
            warn_user(
                f"precision='bf16' asked for, but this {device.type} device has no native bfloat16 "
                "(CPU: AMX or AVX512-BF16; CUDA: compute capability 8.0+): running in fp32"
            )
        return None
    return th.bfloat16


class LowPrecisionCasts:
    """The bf16 copies of the weights used by one update, each cast once.

    ``casts(param)`` returns the copy (cast on first use). Where ``param`` needs a gradient, the copy
    is the cast itself, in the graph (its backward hands the gradient to ``param`` in fp32); a copy
    made without a graph is made again the first time one is needed. After an optimizer step or a
    Polyak update changes a network, ``forget(network)`` drops its copies. Copying this object
    (deepcopy, pickle) gives an empty one.
    """

    def __init__(self, dtype: th.dtype):
        self.dtype = dtype
        self._copies: dict[int, tuple[th.Tensor, th.Tensor]] = {}

    def __call__(self, param: th.Tensor) -> th.Tensor:
        graph = param.requires_grad and th.is_grad_enabled()
        entry = self._copies.get(id(param))
        if entry is None or entry[0] is not param or (graph and entry[1].grad_fn is None):
            entry = (param, param.to(self.dtype) if graph else param.detach().to(self.dtype))
            self._copies[id(param)] = entry
        low = entry[1]
        return low if graph or low.grad_fn is None else low.detach()

    def forget(self, *modules: nn.Module) -> None:
        for module in modules:
            for param in module.parameters():
                self._copies.pop(id(param), None)

    def __deepcopy__(self, memo: dict[int, Any]) -> LowPrecisionCasts:
        return LowPrecisionCasts(self.dtype)

    def __getstate__(self) -> dict[str, Any]:
        return {"dtype": self.dtype, "_copies": {}}


def mlp_forward(layers: nn.Sequential, inputs: th.Tensor, casts: LowPrecisionCasts | None) -> th.Tensor:
    """``layers(inputs)``; with ``casts``, every ``nn.Linear`` but the last runs in low precision.

    The last ``nn.Linear`` and what follows it run in fp32 on its fp32 input (one small
    matrix-vector product per row: cheap, and the network's output is not rounded to bf16's
    8 bits). Modules with parameters other than ``nn.Linear`` run in fp32."""
    if casts is None:
        return layers(inputs)
    modules = list(layers)
    linear = [i for i, module in enumerate(modules) if isinstance(module, nn.Linear)]
    last = linear[-1] if linear else -1
    hidden = inputs
    for i, module in enumerate(modules):
        if i == last:
            output_layer = cast(nn.Linear, module)  # ``last`` indexes an nn.Linear
            hidden = F.linear(hidden.float(), output_layer.weight, output_layer.bias)
        elif isinstance(module, nn.Linear) and i < last:
            bias = None if module.bias is None else casts(module.bias)
            hidden = F.linear(hidden.to(casts.dtype), casts(module.weight), bias)
        elif i < last and any(True for _ in module.parameters(recurse=True)):
            hidden = module(hidden.float())
        else:
            hidden = module(hidden)
    return hidden


class LowPrecisionModule:
    """Mixin for a network whose forward reads ``self.low_precision`` (``None``: fp32)."""

    low_precision: LowPrecisionCasts | None = None


@contextlib.contextmanager
def low_precision(modules: Sequence[nn.Module], dtype: th.dtype | None) -> Iterator[LowPrecisionCasts | None]:
    """Within the block, the ``modules`` (``LowPrecisionModule``s) pass through bf16 with one
    shared, fresh set of casts (``None`` and nothing changes when ``dtype`` is ``None``)."""
    if dtype is None:
        yield None
        return
    casts = LowPrecisionCasts(dtype)
    for module in modules:
        cast(LowPrecisionModule, module).low_precision = casts
    try:
        yield casts
    finally:
        for module in modules:
            cast(LowPrecisionModule, module).low_precision = None


class AutocastTrainMixin:
    """Runs the host algorithm's ``train()`` under ``torch.autocast`` in bf16 (the cache off:
    the host's optimizers change the weights in place inside the region).

    Put it before the host class: ``class UDDPG(AutocastTrainMixin, ..., DDPG)``; it takes the keyword
    ``precision`` and sets it before the rest of the constructor runs (and so before ``_setup_model``)."""

    precision: Precision = "fp32"

    def __init__(self, *args: Any, precision: Precision = "fp32", **kwargs: Any) -> None:
        check_precision(precision)
        self.precision = precision
        super().__init__(*args, **kwargs)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        device = th.device(self.device)  # type: ignore[attr-defined]
        dtype = resolve_dtype(self.precision, device)
        if dtype is None:
            return super().train(gradient_steps, batch_size)  # type: ignore[misc]
        with th.autocast(device_type=device.type, dtype=dtype, cache_enabled=False):
            return super().train(gradient_steps, batch_size)  # type: ignore[misc]
