"""The optimizers of the networks and the soft update of eq. 10.

The default is public torch only: ``torch.optim.Adam`` with ``fused=True`` where this torch's Adam offers it
(:func:`default_optimizer_kwargs`), and the soft update as ``Tensor.lerp_`` per tensor (:func:`polyak_lerp_`).

:class:`FastAdam` is an opt-in (``policy_kwargs=dict(optimizer_class=FastAdam)``): the same fused kernel called
directly, skipping ``Optimizer.step``'s bookkeeping. It uses private torch ops (``torch._fused_adam_``,
``torch._foreach_add_``), which a torch release may drop or change: it checks for them and falls back to
``torch.optim.Adam`` with one warning.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import torch as th

from sb3_ad3.common.checks import warn_user

_warned_no_fused_adam = False


def has_fused_adam() -> bool:
    """Whether this torch has the fused Adam kernel that :class:`FastAdam` calls (a private op)."""
    return callable(getattr(th, "_fused_adam_", None))


def adam_offers_fused() -> bool:
    """Whether this torch's ``torch.optim.Adam`` takes the public ``fused`` argument (torch >= 2.0; CPU
    parameters from torch 2.4)."""
    return "fused" in inspect.signature(th.optim.Adam.__init__).parameters


def default_optimizer_kwargs(
    optimizer_class: type[th.optim.Optimizer], kwargs: dict[str, Any] | None
) -> dict[str, Any]:
    """``kwargs`` with ``fused=True`` added for ``torch.optim.Adam`` when this torch offers it and neither
    ``fused`` nor ``foreach`` was given (the other optimizers' arguments untouched)."""
    kwargs = dict(kwargs or {})
    if optimizer_class is th.optim.Adam and adam_offers_fused() and not {"fused", "foreach"} & set(kwargs):
        kwargs["fused"] = True
    return kwargs


def polyak_lerp_(targets: Sequence[th.Tensor], onlines: Sequence[th.Tensor], tau: float) -> None:
    """``target <- (1 - tau) target + tau online`` for every pair (eq. 10), tensor by tensor with the public
    ``Tensor.lerp_`` (SB3's ``polyak_update`` does the same arithmetic in two calls per tensor)."""
    for target, online in zip(targets, onlines, strict=True):
        target.lerp_(online, tau)


class FastAdam(th.optim.Adam):
    """
    ``torch.optim.Adam`` with ``fused=True`` whose ``step`` calls the fused kernel directly on
    lists prepared once, skipping the generic bookkeeping of ``Optimizer.step`` (hooks, profiler
    scopes, regrouping the tensors by device on every call). For the small networks of
    continuous control on a CPU that bookkeeping costs several times the update itself.

    The result is bit-for-bit that of ``torch.optim.Adam(fused=True)`` (same kernel, same
    arguments; tested), its ``state_dict`` is Adam's, and every case the fast path does not
    cover (several parameter groups, AMSGrad, a closure, a missing gradient, capturable or
    differentiable mode) falls back to ``torch.optim.Adam.step``. A torch without the private kernel
    (``torch._fused_adam_``), or one whose Adam refuses ``fused=True`` on these parameters, gets plain
    ``torch.optim.Adam`` (torch's default implementation), with one warning per process.
    """

    def __init__(self, params: Iterable[Any], lr: float = 1e-3, fused: bool | None = True, **kwargs: Any):
        params = list(params)
        self._fast: tuple[list[th.Tensor], list[th.Tensor], list[th.Tensor], list[th.Tensor]] | None = None
        self._fast_path = bool(fused) and has_fused_adam()
        if fused and not self._fast_path:
            _warn_no_fused_adam("this torch has no torch._fused_adam_")
            fused = None
        try:
            super().__init__(params, lr=lr, fused=fused, **kwargs)
        except (RuntimeError, ValueError) as error:  # e.g. a torch whose fused Adam does not run on this device
            if not fused:
                raise
            _warn_no_fused_adam(f"torch.optim.Adam(fused=True) failed ({error})")
            self._fast_path = False
            super().__init__(params, lr=lr, fused=None, **kwargs)

    def _fast_lists(self) -> tuple[list[th.Tensor], list[th.Tensor], list[th.Tensor], list[th.Tensor]] | None:
        if self._fast is not None:
            return self._fast
        if not self._fast_path or len(self.param_groups) != 1:
            return None
        group = self.param_groups[0]
        if (
            not group.get("fused")
            or group["amsgrad"]
            or group["capturable"]
            or group["differentiable"]
            or group.get("decoupled_weight_decay", False)
        ):
            return None
        params = list(group["params"])
        if not all(p in self.state and "exp_avg" in self.state[p] for p in params):
            return None  # the first step creates the state through Adam itself
        states = [self.state[p] for p in params]
        self._fast = (
            params,
            [s["exp_avg"] for s in states],
            [s["exp_avg_sq"] for s in states],
            [s["step"] for s in states],
        )
        return self._fast

    @th.no_grad()
    def step(self, closure: Callable[[], float] | None = None) -> float | None:  # type: ignore[override]
        # AMP's GradScaler hands fused optimizers its scale and inf flag through these attributes
        amp = getattr(self, "grad_scale", None) is not None or getattr(self, "found_inf", None) is not None
        fast = None if closure is not None or amp else self._fast_lists()
        if fast is None:
            return super().step(closure)
        params, exp_avgs, exp_avg_sqs, steps = fast
        grads = [p.grad for p in params]
        if any(g is None for g in grads):
            return super().step()
        group = self.param_groups[0]
        beta1, beta2 = group["betas"]
        th._foreach_add_(steps, 1)
        th._fused_adam_(
            params,
            grads,  # type: ignore[arg-type]
            exp_avgs,
            exp_avg_sqs,
            [],
            steps,
            lr=group["lr"],
            beta1=beta1,
            beta2=beta2,
            weight_decay=group["weight_decay"],
            eps=group["eps"],
            amsgrad=False,
            maximize=group["maximize"],
            grad_scale=None,
            found_inf=None,
        )
        return None

    def zero_grad(self, set_to_none: bool = True) -> None:
        if self._fast is not None and set_to_none:
            for param in self._fast[0]:
                param.grad = None
        else:
            super().zero_grad(set_to_none)

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        super().load_state_dict(state_dict)
        self._fast = None

    def add_param_group(self, param_group: dict[str, Any]) -> None:
        super().add_param_group(param_group)
        self._fast = None

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        self._fast = None
        self._fast_path = bool(self.param_groups and self.param_groups[0].get("fused")) and has_fused_adam()


def _warn_no_fused_adam(reason: str) -> None:
    global _warned_no_fused_adam
    if _warned_no_fused_adam:
        return
    _warned_no_fused_adam = True
    warn_user(
        f"FastAdam: {reason}; running as torch.optim.Adam with torch's default implementation "
        f"(the same algorithm, slower on small networks; torch {th.__version__})"
    )
