"""A compiled forward pass for small MLP actors (what :class:`agents.NumpyPolicy` runs).

One policy decision is a few dense layers on a ~35-element observation: tens of
thousands of multiply-adds, well under a microsecond of arithmetic. Through numpy it costs
tens of microseconds, almost all of it per-call overhead (one temporary and one dispatch
per layer, per activation, per normalisation step). This kernel does the whole pass in one
compiled call on preallocated buffers, in float32 like the torch network it copies.

``tanh`` is a rational approximation (the one Eigen uses for float32; its largest error
against float64 ``tanh`` is 2.4e-7, a few float32 ulp; ``tests/test_actor_kernel.py``):
``math.tanh`` is a scalar libm call that costs more than the matrix products, while the
polynomial vectorises.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

__all__ = ["ACTIVATIONS", "PackedMLP", "fast_tanh"]

#: activation codes after each linear layer
ACTIVATIONS = {"none": 0, "tanh": 1, "relu": 2}

_A = (4.89352455891786e-03, 6.37261928875436e-04, 1.48572235717979e-05, 5.12229709037114e-08,
      -8.60467152213735e-11, 2.00018790482477e-13, -2.76076847742355e-16)
_B = (4.89352518554385e-03, 2.26843463243900e-03, 1.18534705686654e-04, 1.19825839466702e-06)
_CLAMP = 7.90531110763549805


@nb.njit(cache=True, fastmath=True, inline="always")
def _tanh(x):
    x = min(max(x, -_CLAMP), _CLAMP)
    x2 = x * x
    p = _A[6]
    p = p * x2 + _A[5]
    p = p * x2 + _A[4]
    p = p * x2 + _A[3]
    p = p * x2 + _A[2]
    p = p * x2 + _A[1]
    p = (p * x2 + _A[0]) * x
    q = ((_B[3] * x2 + _B[2]) * x2 + _B[1]) * x2 + _B[0]
    return p / q


@nb.njit(cache=True, fastmath=True)
def _fast_tanh_array(x, out):
    for i in range(x.size):
        out[i] = _tanh(x[i])


def fast_tanh(x: NDArray) -> NDArray[np.float32]:
    """The kernel's tanh, elementwise, in float32 (exposed to test its accuracy)."""
    x = np.ascontiguousarray(x, dtype=np.float32).ravel()
    out = np.empty_like(x)
    _fast_tanh_array(x, out)
    return out


@nb.njit(cache=True, fastmath=True, inline="always")
def _dot(w, start, x, n):
    acc = np.float32(0.0)
    for i in range(n):
        acc += w[start + i] * x[i]
    return acc


@nb.njit(cache=True, fastmath=True)
def _forward(obs, floats, ints, out):
    """``out[n] = MLP(clip((obs[n] - shift) * scale))`` for every row ``n``.

    Four arguments, not a dozen: unboxing each one costs ~0.1 us, as much as a layer.
    ``ints = [n_layers, squash, dims (n_layers + 1), activations (n_layers)]``;
    ``floats = [clip, shift (d0), scale (d0), then per layer W^T (d_out, d_in) row-major
    and b (d_out)]``.
    """
    n_layers, squash = ints[0], ints[1]
    dims = ints[2:3 + n_layers]
    acts = ints[3 + n_layers:3 + 2 * n_layers]
    clip = floats[0]
    d0 = dims[0]
    width = 0
    for k in range(n_layers + 1):
        width = max(width, dims[k])
    x = np.empty(width, np.float32)
    y = np.empty(width, np.float32)
    for n in range(obs.shape[0]):
        for i in range(d0):
            z = (obs[n, i] - floats[1 + i]) * floats[1 + d0 + i]
            x[i] = min(max(z, -clip), clip)
        off = 1 + 2 * d0
        for layer in range(n_layers):
            din, dout = dims[layer], dims[layer + 1]
            bias = off + din * dout
            # one dot product per output along a contiguous row of W^T: fastmath lets
            # LLVM vectorise the reduction
            for j in range(dout):
                y[j] = _dot(floats, off + j * din, x, din) + floats[bias + j]
            act = acts[layer]
            if act == 1:
                for j in range(dout):
                    y[j] = _tanh(y[j])
            elif act == 2:
                for j in range(dout):
                    y[j] = max(y[j], np.float32(0.0))
            off = bias + dout
            x, y = y, x
        for j in range(dims[n_layers]):
            v = _tanh(x[j]) if squash else x[j]
            out[n, j] = min(max(v, -1.0), 1.0)


class PackedMLP:
    """An MLP actor packed into flat float32 arrays for :func:`_forward`.

    Parameters
    ----------
    weights, biases : lists of arrays
        ``W (d_in, d_out)`` and ``b (d_out,)`` per linear layer.
    activations : list of str
        ``"none"``, ``"tanh"`` or ``"relu"`` after each linear layer.
    squash : bool
        A final ``tanh`` (SAC's squashed Gaussian mean).
    obs_mean, obs_var, clip_obs, epsilon
        VecNormalize's statistics (``None``: no normalisation).
    """

    def __init__(self, weights: list[NDArray], biases: list[NDArray], activations: list[str],
                 squash: bool, obs_mean: NDArray | None = None, obs_var: NDArray | None = None,
                 clip_obs: float = 10.0, epsilon: float = 1e-8) -> None:
        dims = [weights[0].shape[0]] + [w.shape[1] for w in weights]
        for k, (w, b) in enumerate(zip(weights, biases)):
            if w.shape != (dims[k], dims[k + 1]) or b.shape != (dims[k + 1],):
                raise ValueError(f"layer {k}: W {w.shape} and b {b.shape} do not chain "
                                 f"from width {dims[k]}")
        self.dims = dims
        d = dims[0]
        if obs_mean is None:
            shift, scale = np.zeros(d), np.ones(d)
            clip = 3e38  # no clipping (not inf: the kernel runs fastmath)
        else:
            shift = np.asarray(obs_mean, dtype=np.float64)
            scale = 1.0 / np.sqrt(np.asarray(obs_var, dtype=np.float64) + epsilon)
            clip = float(clip_obs)
        parts = [np.array([clip]), shift, scale]
        parts += [a for w, b in zip(weights, biases) for a in (np.asarray(w).T.ravel(), b)]
        self.floats = np.concatenate(parts).astype(np.float32)
        self.ints = np.array([len(weights), int(bool(squash)), *dims,
                              *[ACTIVATIONS[a] for a in activations]], dtype=np.int64)

    @property
    def obs_dim(self) -> int:
        return self.dims[0]

    def __call__(self, obs: NDArray) -> NDArray[np.float32]:
        """Actions ``(N, a)`` for observations ``(N, d)`` (float32, C order)."""
        if obs.dtype != np.float32 or not obs.flags.c_contiguous:
            obs = np.ascontiguousarray(obs, dtype=np.float32)
        out = np.empty((obs.shape[0], self.dims[-1]), np.float32)
        _forward(obs, self.floats, self.ints, out)
        return out
