"""A compiled forward pass for small MLP actors (what :class:`agents.NumpyPolicy` runs).

One policy decision is a few dense layers on a ~35-element observation: tens of
thousands of multiply-adds, well under a microsecond of arithmetic. Through numpy it costs
tens of microseconds, almost all of it per-call overhead (one temporary and one dispatch
per layer, per activation, per normalisation step). This kernel does the whole pass in one
compiled call on preallocated buffers, in float32 like the torch network it copies.

``tanh`` is a rational approximation (the one Eigen uses for float32; its largest error
against float64 ``tanh`` is 2.6e-7, a few float32 ulp; ``tests/test_actor_kernel.py``):
``math.tanh`` is a scalar libm call that costs more than the matrix products, while the
polynomial vectorises (with ``error_model="numpy"``: numba's default Python error model
guards every float division against zero, which stops LLVM from vectorising the loop).
"""

from __future__ import annotations

from collections.abc import Callable

import numba as nb
import numpy as np
from numpy.typing import NDArray

__all__ = ["ACTIVATIONS", "PackedMLP", "PackedMLPStack", "fast_tanh", "is_kernel_array"]

#: activation codes after each linear layer
ACTIVATIONS = {"none": 0, "tanh": 1, "relu": 2}

# float32 constants: float64 ones would promote the whole polynomial to float64
_A1, _A3, _A5, _A7, _A9, _A11, _A13 = (np.float32(v) for v in (
    4.89352455891786e-03, 6.37261928875436e-04, 1.48572235717979e-05, 5.12229709037114e-08,
    -8.60467152213735e-11, 2.00018790482477e-13, -2.76076847742355e-16))
_B0, _B2, _B4, _B6 = (np.float32(v) for v in (
    4.89352518554385e-03, 2.26843463243900e-03, 1.18534705686654e-04, 1.19825839466702e-06))
_CLAMP = np.float32(7.90531110763549805)


@nb.njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _tanh(x):
    x = min(max(x, -_CLAMP), _CLAMP)
    x2 = x * x
    p = _A13
    p = p * x2 + _A11
    p = p * x2 + _A9
    p = p * x2 + _A7
    p = p * x2 + _A5
    p = p * x2 + _A3
    p = (p * x2 + _A1) * x
    q = ((_B6 * x2 + _B4) * x2 + _B2) * x2 + _B0
    return p / q


@nb.njit(cache=True, fastmath=True, error_model="numpy")
def _fast_tanh_array(x, out):
    for i in range(x.size):
        out[i] = _tanh(x[i])


def fast_tanh(x: NDArray) -> NDArray[np.float32]:
    """The kernel's tanh, elementwise, in float32 (exposed to test its accuracy)."""
    x = np.ascontiguousarray(x, dtype=np.float32).ravel()
    out = np.empty_like(x)
    _fast_tanh_array(x, out)
    return out


def is_kernel_array(a: object) -> bool:
    """Whether ``a`` is what the kernels' entry points (:attr:`PackedMLP.entry`) may be
    given: a C-contiguous 2-D float32 numpy array."""
    return (type(a) is np.ndarray and a.dtype == np.float32 and a.ndim == 2
            and a.flags.c_contiguous)


def _entry_point(kernel) -> Callable[..., bool]:
    """The compiled entry point of a kernel compiled for one signature.

    Called directly it skips the dispatcher's matching of argument types: 0.6-0.8 us of a
    three-robot decision in the env's loop (4.3 -> 3.7 us), where a call's code is out of
    cache. It checks the arrays' dtypes but neither their dimensions nor their layout: a
    transposed array is read as if it were C-contiguous and a 1-D one as 2-D (out of
    bounds), so a caller passes only arrays :func:`is_kernel_array` accepts."""
    return kernel.overloads[kernel.signatures[0]].entry_point


@nb.njit(cache=True, fastmath=True, error_model="numpy")
def _matvec(W, x, b, y):
    """``y = W x + b``, four rows at a time: each load of ``x[i]`` feeds four dot products
    (measured 2x faster than one row at a time on a 128 x 128 layer)."""
    dout, din = W.shape
    j = 0
    while j + 4 <= dout:
        a0 = a1 = a2 = a3 = np.float32(0.0)
        for i in range(din):
            xi = x[i]
            a0 += W[j, i] * xi
            a1 += W[j + 1, i] * xi
            a2 += W[j + 2, i] * xi
            a3 += W[j + 3, i] * xi
        y[j] = a0 + b[j]
        y[j + 1] = a1 + b[j + 1]
        y[j + 2] = a2 + b[j + 2]
        y[j + 3] = a3 + b[j + 3]
        j += 4
    while j < dout:
        acc = np.float32(0.0)
        for i in range(din):
            acc += W[j, i] * x[i]
        y[j] = acc + b[j]
        j += 1


@nb.njit(cache=True, fastmath=True, error_model="numpy")
def _matvec_rows(W, X, b, Y, din):
    """:func:`_matvec` on every row ``n`` of a batch: ``Y[n] = W X[n, :din] + b``.

    The batch's rows run inside each four-row block of ``W``, so that a block is read from
    memory once for the whole batch (a shared policy's robots), not once per row: 7-25%
    off three to six rows, hot. Each dot product is still its own loop over ``i``, as in
    :func:`_matvec`, so every row's result is the same bit for bit (fused into one loop
    over ``i`` the rows ran 10-30% faster, but LLVM summed them in another order: other
    actions than the shipped policies were benchmarked with). One row goes to
    :func:`_matvec` itself: through this loop it ran 10-15% slower."""
    dout = W.shape[0]
    j = 0
    while j + 4 <= dout:
        for n in range(X.shape[0]):
            a0 = a1 = a2 = a3 = np.float32(0.0)
            for i in range(din):
                xi = X[n, i]
                a0 += W[j, i] * xi
                a1 += W[j + 1, i] * xi
                a2 += W[j + 2, i] * xi
                a3 += W[j + 3, i] * xi
            Y[n, j] = a0 + b[j]
            Y[n, j + 1] = a1 + b[j + 1]
            Y[n, j + 2] = a2 + b[j + 2]
            Y[n, j + 3] = a3 + b[j + 3]
        j += 4
    while j < dout:
        for n in range(X.shape[0]):
            acc = np.float32(0.0)
            for i in range(din):
                acc += W[j, i] * X[n, i]
            Y[n, j] = acc + b[j]
        j += 1


@nb.njit(nb.boolean(nb.float32[:, ::1], nb.float32[::1], nb.int64[::1], nb.float32[:, ::1]),
          cache=True, fastmath=True, error_model="numpy")
def _forward(obs, floats, ints, out):
    """``out[n] = MLP(clip((obs[n] - shift) * scale))`` for every row ``n``, layer by layer
    over the whole batch (:func:`_matvec_rows`).

    Four arguments, not a dozen: unboxing each one costs ~0.1 us, as much as a layer.
    ``ints = [n_layers, squash, dims (n_layers + 1), activations (n_layers)]``;
    ``floats = [clip, shift (d0), scale (d0), then per layer W^T (d_out, d_in) row-major
    and b (d_out)]``.
    """
    n_layers, squash = ints[0], ints[1]
    dims = ints[2:3 + n_layers]
    rows = obs.shape[0]
    if obs.shape[1] != dims[0] or out.shape[1] != dims[n_layers] or out.shape[0] != rows:
        return False
    acts = ints[3 + n_layers:3 + 2 * n_layers]
    clip = floats[0]
    d0 = dims[0]
    width = 0
    for k in range(n_layers + 1):
        width = max(width, dims[k])
    bufs = np.empty((2, rows, width), np.float32)
    for n in range(rows):  # row by row on 1-D views: 2-D indexing here cost 10% of a row
        x = bufs[0, n]
        for i in range(d0):
            z = (obs[n, i] - floats[1 + i]) * floats[1 + d0 + i]
            x[i] = min(max(z, -clip), clip)
    off = 1 + 2 * d0
    cur = 0
    for layer in range(n_layers):
        din, dout = dims[layer], dims[layer + 1]
        # 2-D views of the flat parameters: with plain flat indexing LLVM did not
        # vectorise the dot products (measured 4x slower)
        W = floats[off:off + din * dout].reshape((dout, din))
        bias = floats[off + din * dout:off + din * dout + dout]
        if rows == 1:
            _matvec(W, bufs[cur, 0, :din], bias, bufs[1 - cur, 0, :dout])
        else:
            _matvec_rows(W, bufs[cur], bias, bufs[1 - cur], din)
        act = acts[layer]
        for n in range(rows):
            y = bufs[1 - cur, n, :dout]
            if act == 1:
                for j in range(dout):
                    y[j] = _tanh(y[j])
            elif act == 2:
                for j in range(dout):
                    y[j] = max(y[j], np.float32(0.0))
        off += din * dout + dout
        cur = 1 - cur
    one = np.float32(1.0)
    for n in range(rows):
        x = bufs[cur, n]
        for j in range(dims[n_layers]):
            v = _tanh(x[j]) if squash else x[j]
            out[n, j] = min(max(v, -one), one)
    return True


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
        self.params = (self.floats, self.ints)

    @property
    def obs_dim(self) -> int:
        return self.dims[0]

    @property
    def entry(self) -> Callable[..., bool]:
        """``entry(obs, *params, out)`` is ``self(obs, out)`` without its checks, for a
        caller deciding every step: the compiled kernel's own entry point (see
        :func:`_entry_point`), returning False where a width does not fit. Only for arrays
        :func:`is_kernel_array` accepts. (A property: a compiled entry point does not
        pickle, so it is not kept on the object.)"""
        return _entry_point(_forward)

    def __call__(self, obs: NDArray, out: NDArray[np.float32] | None = None) -> NDArray[np.float32]:
        """Actions ``(N, a)`` for observations ``(N, d)``; a wrong shape is a ValueError.

        ``out``: a C-contiguous float32 ``(N, a)`` array to write them into and return (a
        caller deciding every step keeps one: a fresh array costs ~0.3 us, a tenth of a
        small actor's decision); None: a new array.

        Kept to the fewest Python operations: on one observation the call costs about as
        much as the network itself. The kernel has one signature, so numba rejects any
        other array type at the call (a TypeError, no compilation) and the fast path needs
        no type checks here; the kernel checks the widths itself."""
        try:
            if out is None:
                out = np.empty((len(obs), self.dims[-1]), np.float32)
            ok = _forward(obs, self.floats, self.ints, out)
        except TypeError:  # not a C-contiguous 2-D float32 array: convert once
            obs = np.ascontiguousarray(obs, dtype=np.float32)
            if obs.ndim != 2:
                raise ValueError(f"observations must have shape (N, {self.dims[0]}), "
                                 f"got {obs.shape}") from None
            if out is None:
                out = np.empty((len(obs), self.dims[-1]), np.float32)
            elif not (type(out) is np.ndarray and out.dtype == np.float32 and out.ndim == 2
                      and out.flags.c_contiguous):
                raise ValueError(f"out must be a C-contiguous float32 array of shape "
                                 f"({len(obs)}, {self.dims[-1]}), got "
                                 f"{getattr(out, 'dtype', type(out).__name__)} "
                                 f"{getattr(out, 'shape', '')}") from None
            ok = _forward(obs, self.floats, self.ints, out)
        if not ok:
            if out.shape != (len(obs), self.dims[-1]):
                raise ValueError(f"out must have shape ({len(obs)}, {self.dims[-1]}), "
                                 f"got {out.shape}")
            raise ValueError(f"observations must have shape (N, {self.dims[0]}), "
                             f"got {obs.shape}")
        return out


@nb.njit(nb.boolean(nb.float32[:, ::1], nb.float32[::1], nb.int64[::1], nb.int64[::1],
                    nb.float32[:, ::1]), cache=True, fastmath=True, error_model="numpy")
def _forward_each(obs, floats, ints, offsets, out):
    """Row ``n`` through MLP ``n`` (parameters ``floats[offsets[n]:offsets[n + 1]]``, one
    architecture ``ints`` for all): :func:`_forward` on each row, in one call."""
    if obs.shape[0] != offsets.shape[0] - 1:
        return False
    ok = True
    for n in range(obs.shape[0]):
        ok &= _forward(obs[n:n + 1], floats[offsets[n]:offsets[n + 1]], ints, out[n:n + 1])
    return ok


class PackedMLPStack:
    """Several :class:`PackedMLP` of one architecture, one for each row of a batch: the
    independent actors of a team (one per robot) in one compiled call.

    ``stack(obs)[n]`` equals ``mlps[n](obs[n:n + 1])[0]`` bit for bit (the same kernel runs
    each row); one call instead of one per robot saves the per-call overhead, which is most
    of a small actor's decision.

    Parameters
    ----------
    mlps : list of PackedMLP
        The actors, in the rows' order; all with the same layer sizes, activations and
        squash (else a ValueError naming the first that differs).
    """

    def __init__(self, mlps: list[PackedMLP]) -> None:
        if not mlps:
            raise ValueError("PackedMLPStack: no MLPs")
        first = mlps[0]
        for k, m in enumerate(mlps):
            if not np.array_equal(m.ints, first.ints):
                raise ValueError(f"PackedMLPStack: MLP {k} has another architecture (dims "
                                 f"{m.dims}) than MLP 0 (dims {first.dims})")
        self.dims, self.ints = first.dims, first.ints
        self.floats = np.concatenate([m.floats for m in mlps])
        self.offsets = np.cumsum([0] + [m.floats.size for m in mlps]).astype(np.int64)
        self.params = (self.floats, self.ints, self.offsets)

    @property
    def entry(self) -> Callable[..., bool]:
        """As :attr:`PackedMLP.entry`: ``entry(obs, *params, out)``, unchecked."""
        return _entry_point(_forward_each)

    @staticmethod
    def fits(mlps: list[PackedMLP]) -> bool:
        """Whether ``mlps`` share one architecture (so that they can be stacked)."""
        return bool(mlps) and all(np.array_equal(m.ints, mlps[0].ints) for m in mlps)

    @property
    def obs_dim(self) -> int:
        return self.dims[0]

    def __call__(self, obs: NDArray, out: NDArray[np.float32] | None = None) -> NDArray[np.float32]:
        """Actions ``(n, a)`` for observations ``(n, d)``, row ``n`` by MLP ``n``; ``out``
        as in :meth:`PackedMLP.__call__`."""
        obs = np.ascontiguousarray(obs, dtype=np.float32)
        shape = (len(self.offsets) - 1, self.dims[-1])
        if out is None:
            out = np.empty((len(obs), self.dims[-1]), np.float32)
        elif not (type(out) is np.ndarray and out.dtype == np.float32 and out.flags.c_contiguous
                  and out.shape == shape):
            raise ValueError(f"out must be a C-contiguous float32 array of shape {shape}, got "
                             f"{getattr(out, 'dtype', type(out).__name__)} "
                             f"{getattr(out, 'shape', '')}")
        if obs.ndim != 2 or not _forward_each(obs, self.floats, self.ints, self.offsets, out):
            raise ValueError(f"observations must have shape ({len(self.offsets) - 1}, "
                             f"{self.dims[0]}), got {obs.shape}")
        return out
