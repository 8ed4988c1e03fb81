"""Adam with less per-call overhead: the same fused kernel as ``torch.optim.Adam(fused=True)``."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import torch as th


class FastAdam(th.optim.Adam):
    """
    ``torch.optim.Adam`` with ``fused=True`` whose ``step`` calls the fused kernel directly on
    lists prepared once, skipping the generic bookkeeping of ``Optimizer.step`` (hooks, profiler
    scopes, regrouping the tensors by device on every call). For the small networks of
    continuous control on a CPU that bookkeeping costs several times the update itself.

    The result is bit-for-bit that of ``torch.optim.Adam(fused=True)`` (same kernel, same
    arguments; tested), its ``state_dict`` is Adam's, and every case the fast path does not
    cover (several parameter groups, AMSGrad, a closure, a missing gradient, capturable or
    differentiable mode) falls back to ``torch.optim.Adam.step``.
    """

    def __init__(self, params: Iterable[Any], lr: float = 1e-3, fused: bool | None = True, **kwargs: Any):
        super().__init__(params, lr=lr, fused=fused, **kwargs)
        self._fast: tuple[list[th.Tensor], list[th.Tensor], list[th.Tensor], list[th.Tensor]] | None = None

    def _fast_lists(self) -> tuple[list[th.Tensor], list[th.Tensor], list[th.Tensor], list[th.Tensor]] | None:
        if self._fast is not None:
            return self._fast
        if len(self.param_groups) != 1:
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
