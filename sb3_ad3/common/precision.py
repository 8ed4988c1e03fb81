"""The arithmetic of the updates: the fp32 matrix-product kernel, and the ``precision="bf16"`` option.

**fp32 (the default).** The update computes in fp32. On a CPU, torch sends fp32 matrix products to MKL; on
some CPUs (measured on an AMD EPYC, Zen 5) MKL's fp32 GEMM runs at about half the speed of the oneDNN fp32
GEMM that torch also ships. torch's public setting ``torch.backends.mkldnn.matmul.fp32_precision = "bf16"``
sends fp32 products to oneDNN and *allows* oneDNN to compute them in bf16: a CPU with AMX does so (a precision
change), one without computes in fp32. :func:`fast_fp32_matmul` applies that setting for the duration of an
update only (torch's global state is restored when it ends), and only where a run-time check finds oneDNN's
products exact to fp32 on this CPU: each product shape of the model's layers is computed both ways against a
float64 reference, once per process, and the route is taken when its relative error is at most
:data:`MAX_RELATIVE_ERROR` or 4 times that of torch's default kernel, whichever is larger (fp32's error here is
2-4e-7; bf16's is 4e-3). Elsewhere torch's default kernel runs, and the reason is logged. A setting the user
made (any value of those settings but torch's default ``"none"``) is left as it is.

**bf16 (``precision="bf16"``).** The network passes of the update run under ``torch.autocast`` in bfloat16
(its weight cache off: the optimizers change the weights in place inside the region). Master weights,
optimizer states, targets and the Polyak update stay fp32, and so does what eq. 8's sign is computed from
(AD3's update runs those passes under :func:`fp32_passes`). A device without native bf16 (CPU: AMX or
AVX512-BF16; CUDA: compute capability 8.0+) warns once and runs fp32.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterable, Iterator
from typing import Any, Literal

import torch as th
from torch import nn

from sb3_ad3.common.checks import warn_user

Precision = Literal["fp32", "bf16"]
PRECISIONS: tuple[str, ...] = ("fp32", "bf16")

#: the relative error (Frobenius norm, against float64) below which a product counts as fp32 arithmetic
MAX_RELATIVE_ERROR = 1e-6

logger = logging.getLogger(__name__)
#: ``torch.backends.mkldnn``, whose settings (``fp32_precision``, ``matmul``) torch adds at run time
_MKLDNN: Any = th.backends.mkldnn
_warned_devices: set[str] = set()
#: per product shape (m, k, n): the relative errors of torch's default fp32 kernel and of the oneDNN route
_route_errors: dict[tuple[int, int, int], tuple[float, float]] = {}


def check_precision(precision: Any) -> None:
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")


def has_fast_bf16(device: th.device) -> bool:
    """Whether ``device`` multiplies bf16 matrices natively (CUDA with bf16; a CPU with AMX or
    AVX512-BF16). Elsewhere torch emulates bf16, which is slower than fp32."""
    if device.type == "cuda":
        return th.cuda.is_available() and th.cuda.is_bf16_supported()
    if device.type == "cpu":
        capabilities = th.cpu.get_capabilities()
        return any(bool(capabilities.get(name)) for name in ("amx_bf16", "avx512_bf16", "bf16"))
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


def autocast(precision: Precision, device: th.device) -> contextlib.AbstractContextManager[Any]:
    """The network passes of an update at ``precision``: ``torch.autocast`` in bf16 (cache off), or nothing."""
    dtype = resolve_dtype(precision, device)
    if dtype is None:
        return contextlib.nullcontext()
    return th.autocast(device_type=device.type, dtype=dtype, cache_enabled=False)


def fp32_passes(device: th.device) -> contextlib.AbstractContextManager[Any]:
    """fp32 passes inside an update at any precision (``torch.autocast`` disabled; nothing changes in fp32)."""
    return th.autocast(device_type=device.type, enabled=False)


def _relative_error(product: th.Tensor, exact: th.Tensor) -> float:
    return float((product.double() - exact).norm() / exact.norm())


@contextlib.contextmanager
def _fp32_matmul_setting(value: str) -> Iterator[None]:
    """``torch.backends.mkldnn.matmul.fp32_precision = value`` within the block ("bf16": the oneDNN route)."""
    matmul: Any = _MKLDNN.matmul
    previous = matmul.fp32_precision
    matmul.fp32_precision = value
    try:
        yield
    finally:
        matmul.fp32_precision = previous


def route_errors(m: int, k: int, n: int) -> tuple[float, float]:
    """Relative errors against float64 of an (m, k) @ (k, n) fp32 product of unit normal numbers: torch's
    default kernel, and the oneDNN route (computed once per shape and process)."""
    if (m, k, n) not in _route_errors:
        gen = th.Generator().manual_seed(m * 1_000_003 + k * 1009 + n)
        a, b = th.randn(m, k, generator=gen), th.randn(k, n, generator=gen)
        exact = a.double() @ b.double()
        with _fp32_matmul_setting("ieee"):  # torch's default kernel, whatever is set around
            default = _relative_error(a @ b, exact)
        with _fp32_matmul_setting("bf16"):
            routed = _relative_error(a @ b, exact)
        _route_errors[(m, k, n)] = (default, routed)
    return _route_errors[(m, k, n)]


def product_shapes(modules: Iterable[nn.Module], batch_size: int) -> list[tuple[int, int, int]]:
    """The matrix products of an update of the ``nn.Linear`` layers of ``modules`` on ``batch_size`` rows: each
    layer's forward (batch, in) @ (in, out), and its weight gradient (in, batch) @ (batch, out)."""
    shapes: set[tuple[int, int, int]] = set()
    for module in modules:
        for layer in module.modules():
            if isinstance(layer, nn.Linear):
                shapes.add((batch_size, layer.in_features, layer.out_features))
                shapes.add((layer.in_features, batch_size, layer.out_features))
    return sorted(shapes)


def onednn_fp32_is_exact(shapes: Iterable[tuple[int, int, int]]) -> tuple[bool, str]:
    """Whether the oneDNN route computes the products of ``shapes`` in fp32 on this CPU, and why (or why not)."""
    if not th.backends.mkldnn.is_available():
        return False, "this torch has no oneDNN"
    worst = 0.0
    for m, k, n in shapes:
        default, routed = route_errors(m, k, n)
        if routed > max(MAX_RELATIVE_ERROR, 4 * default):
            return False, (
                f"oneDNN's ({m}, {k}) @ ({k}, {n}) product has a relative error of {routed:.1e} against float64 "
                f"on this CPU (torch's default fp32 kernel: {default:.1e}): it is not fp32 arithmetic here"
            )
        worst = max(worst, routed)
    return True, f"fp32 products checked against float64 on this CPU (relative error up to {worst:.1e})"


def default_fp32_matmul_settings() -> bool:
    """Whether torch's fp32 matrix-product settings are torch's defaults (nothing set by the user)."""
    mkldnn = _MKLDNN
    return (
        mkldnn.matmul.fp32_precision == "none"
        and mkldnn.fp32_precision == "none"
        and getattr(th.backends, "fp32_precision", "none") == "none"
    )


@contextlib.contextmanager
def fast_fp32_matmul(device: th.device, use_route: bool) -> Iterator[None]:
    """Within the block, fp32 matrix products on a CPU go to oneDNN (when ``use_route``, the outcome of
    :func:`onednn_fp32_is_exact`, and torch's settings are its defaults); torch's settings are restored after."""
    if not use_route or device.type != "cpu" or not default_fp32_matmul_settings():
        yield
        return
    with _fp32_matmul_setting("bf16"):
        yield


@contextlib.contextmanager
def fp32_matmul_route(model: Any) -> Iterator[None]:
    """The oneDNN route (checked as :func:`onednn_fp32_is_exact`) around anything ``model`` (any SB3 algorithm)
    does in the block: its updates at ``model.batch_size`` rows and its single-row actions. The benchmark runner
    puts ``learn`` in it, so that SB3's own algorithms (TD3, DDPG, TQC) run on the kernel ours run on."""
    device = th.device(model.device)
    use_route = False
    if device.type == "cpu":
        modules = list(model.policy.modules())
        shapes = product_shapes(modules, getattr(model, "batch_size", 1)) + product_shapes(modules, 1)
        use_route, why = onednn_fp32_is_exact(shapes)
        logger.info(
            "%s: fp32 matrix products through %s: %s",
            type(model).__name__,
            "oneDNN" if use_route else "torch's default kernel",
            why,
        )
    with fast_fp32_matmul(device, use_route):
        yield


class MatmulRouteMixin:
    """Decides once per model whether its updates take the oneDNN fp32 route (:func:`onednn_fp32_is_exact`
    on the shapes of its layers), and says why in ``matmul_route``."""

    matmul_route: str = ""
    _use_matmul_route: bool | None = None

    def fp32_matmul(self, batch_size: int) -> contextlib.AbstractContextManager[None]:
        device = th.device(self.device)  # type: ignore[attr-defined]
        if self._use_matmul_route is None:
            if device.type != "cpu":
                self._use_matmul_route, self.matmul_route = False, f"torch's kernels ({device.type})"
            else:
                shapes = product_shapes(self.policy.modules(), batch_size)  # type: ignore[attr-defined]
                self._use_matmul_route, why = onednn_fp32_is_exact(shapes)
                self.matmul_route = ("oneDNN: " if self._use_matmul_route else "torch's default kernel: ") + why
                logger.info("%s: fp32 matrix products through %s", type(self).__name__, self.matmul_route)
        return fast_fp32_matmul(device, self._use_matmul_route)

    def _excluded_save_params(self) -> list[str]:
        # decided on the machine that runs the model, never loaded from a file
        return [*super()._excluded_save_params(), "matmul_route", "_use_matmul_route"]  # type: ignore[misc]


class PrecisionTrainMixin(MatmulRouteMixin):
    """Runs the host algorithm's ``train()`` on the fp32 matmul route (:class:`MatmulRouteMixin`) and, with
    ``precision="bf16"``, under ``torch.autocast`` in bf16 (:func:`autocast`).

    Put it before the host class: ``class UDDPG(PrecisionTrainMixin, ..., DDPG)``; it takes the keyword
    ``precision`` and sets it before the rest of the constructor runs (and so before ``_setup_model``)."""

    precision: Precision = "fp32"

    def __init__(self, *args: Any, precision: Precision = "fp32", **kwargs: Any) -> None:
        check_precision(precision)
        self.precision = precision
        super().__init__(*args, **kwargs)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        device = th.device(self.device)  # type: ignore[attr-defined]
        with self.fp32_matmul(batch_size), autocast(self.precision, device):
            return super().train(gradient_steps, batch_size)  # type: ignore[misc]
