"""The array backend on torch tensors: the same closures over batches on any device.

Every operation has the numpy backend's semantics (engine/backends.py, ``_Array``), in
float64, to the same bits: the EPS division rule, NaN through every operation, ``maximum`` as
``a >= b or a is NaN ? a : b``, NaN -> 0 and +-inf -> +-1e12 in ``sanitize``. Results stay on the device of the state's tensors; nothing is copied to the host
per step. On the CPU, stages no row is in are skipped (``has``); on a GPU, ``has`` answers
without a device sync, so stage tracking evaluates every stage's gate and completion and
selects per row.

torch is optional: this module imports it on first use, and :func:`is_tensor` answers without
importing it (no state can hold a tensor before torch is imported).
"""

from __future__ import annotations

import contextlib
import math
import sys
from typing import Any

from recospec.engine.backends import ARRAY, BIG, EPS, ShapeError, _Singleton

_TORCH: Any = None  # the module, once imported
_TENSOR: Any = None


def _torch():
    global _TORCH, _TENSOR
    if _TORCH is None:
        import torch

        _TORCH, _TENSOR = torch, torch.Tensor
    return _TORCH


def is_tensor(x: Any) -> bool:
    """Whether ``x`` is a torch tensor; never imports torch."""
    if _TENSOR is None:
        if "torch" not in sys.modules:
            return False
        _torch()
    return isinstance(x, _TENSOR)


def on_cpu(device) -> bool:
    """Whether ``device`` (a torch device, its name, or None for the default) is the CPU."""
    if device is None:
        return True
    return _torch().device(device).type == "cpu"


def _plain(x):
    """A numpy scalar or 0-d array (a constant folded by the numpy rules) as a Python value."""
    return x.item() if hasattr(x, "item") and getattr(x, "ndim", 0) == 0 else x


class _Torch(_Singleton):
    batched = True
    name = "torch"
    _global = "TORCH"

    # ---- the closures' operations -----------------------------------------------------------
    # Constants (Python numbers) follow the numpy backend exactly, as Python values; a tensor
    # operand makes the result a tensor on its device.

    @staticmethod
    def _f64(x):
        f64 = _torch().float64
        return x if x.dtype == f64 else x.to(f64)

    def div(self, a, b):
        # Both operands as tensors on one device: torch divides a number by a tensor as
        # ``reciprocal(b) * a`` (rounded twice), and its GPU kernel may turn a division by a
        # host number into a multiplication; a tensor by a tensor is IEEE division, the bits
        # Python and numpy give.
        if not is_tensor(b):
            if not is_tensor(a):
                return _plain(ARRAY.div(a, b))
            b = float(b)
            if -EPS < b < EPS:  # the numpy rule: |b| < EPS -> +-EPS, NaN stays NaN
                b = EPS if b >= 0 else -EPS
            a = self._f64(a)
            return a / a.new_full((), b)
        torch = _torch()
        b = self._f64(b)
        eps = torch.full_like(b, EPS).where(b >= 0, -EPS)  # +EPS where b >= 0 (-0.0 too)
        if not is_tensor(a):
            a = b.new_full((), float(a))
        return a / torch.where(b.abs() < EPS, eps, b)

    def maximum(self, a, b):
        if not (is_tensor(a) or is_tensor(b)):
            return _plain(ARRAY.maximum(a, b))
        return self.where((a >= b) | _isnan(a), a, b)  # not torch.maximum: a tie gives a

    def minimum(self, a, b):
        if not (is_tensor(a) or is_tensor(b)):
            return _plain(ARRAY.minimum(a, b))
        return self.where((a <= b) | _isnan(a), a, b)

    def sqrt(self, x):
        if not is_tensor(x):
            return _plain(ARRAY.sqrt(x))
        torch = _torch()
        x = torch.where(x < 0, 0.0, self._f64(x))
        if x.device.type == "cpu":
            # torch's float64 sqrt on the CPU (vectorized through MKL, from 32 elements) is
            # within an ulp, not correctly rounded; numpy's is, the bits Python's math.sqrt gives
            return torch.as_tensor(ARRAY.sqrt(x.detach().numpy()))
        return torch.sqrt(x)  # CUDA's double sqrt is IEEE round-to-nearest

    @staticmethod
    def absolute(x):
        return x.abs() if is_tensor(x) else _plain(ARRAY.absolute(x))

    def land(self, a, b):
        if not (is_tensor(a) or is_tensor(b)):
            return _plain(ARRAY.land(a, b))
        return self.bools(a) & self.bools(b)

    def lor(self, a, b):
        if not (is_tensor(a) or is_tensor(b)):
            return _plain(ARRAY.lor(a, b))
        return self.bools(a) | self.bools(b)

    def lnot(self, a):
        return ~self.bools(a) if is_tensor(a) else _plain(ARRAY.lnot(a))

    def where(self, c, a, b):
        if not is_tensor(c):
            if not (is_tensor(a) or is_tensor(b)):
                return _plain(ARRAY.where(c, a, b))
            return a if c else b
        torch = _torch()
        if not (is_tensor(a) or is_tensor(b)):  # two constants: numpy's result type, on c's device
            dtype = _dtype_of(ARRAY.where(True, a, b))
            a = torch.tensor(a, dtype=dtype, device=c.device)
        return torch.where(self.bools(c), a, b)

    def to_float(self, x):
        return self._f64(x) if is_tensor(x) else _plain(ARRAY.to_float(x))

    def sanitize(self, x):
        if not is_tensor(x):
            return _plain(ARRAY.sanitize(x))
        # clipped to [-BIG, BIG] (NaN stays NaN, +-inf -> +-BIG), then NaN -> 0 in place
        return self._f64(x).clamp(-BIG, BIG).nan_to_num_(nan=0.0)

    @staticmethod
    def quiet():
        """torch never warns on an infinity or a NaN: nothing to silence (numpy's ``quiet``)."""
        return contextlib.nullcontext()

    # ---- arrays the reward keeps per row (``like``: a tensor of the batch, for its device) ---

    @staticmethod
    def owns(x) -> bool:
        return is_tensor(x)

    @staticmethod
    def _device(like):
        return like.device if is_tensor(like) else like

    def zeros(self, n: int, like=None):
        torch = _torch()
        return torch.zeros(n, dtype=torch.float64, device=self._device(like))

    @staticmethod
    def zeros_like(a):
        return _torch().zeros_like(a)

    def ones(self, n: int, like=None):
        torch = _torch()
        return torch.ones(n, dtype=torch.float64, device=self._device(like))

    def stages(self, n: int, value: int, like=None):
        torch = _torch()
        return torch.full((n,), value, dtype=torch.int64, device=self._device(like))

    def table(self, values, dtype: str = "float", like=None):
        torch = _torch()
        kind = {"float": torch.float64, "bool": torch.bool, "int": torch.int64}[dtype]
        return torch.tensor(list(values), dtype=kind, device=self._device(like))

    @staticmethod
    def single_value(u):
        """As numpy's, on the CPU; on a device None (asking would be a device sync)."""
        if u.device.type != "cpu" or not len(u):
            return None
        first = u[0]
        return int(first) if bool((u == first).all()) else None

    @staticmethod
    def lookup(table, index):
        """``table[index]`` by ``index_select``: about 4x faster than indexing on the CPU."""
        return table.index_select(0, index)

    @staticmethod
    def bools(x):
        if not is_tensor(x):
            return bool(x) if not hasattr(x, "ndim") or x.ndim == 0 else ARRAY.bools(x)
        torch = _torch()
        return x if x.dtype == torch.bool else x != 0  # NaN counts as true, as in numpy

    def floats(self, x):
        return self.to_float(x)

    @staticmethod
    def float_copy(x):
        """A float64 copy of a tensor, on its device."""
        return x.to(_torch().float64, copy=True)

    def rows(self, x, size: int, like=None):
        torch = _torch()
        if not is_tensor(x):
            return torch.full((size,), float(_plain(ARRAY.to_float(x))), dtype=torch.float64,
                              device=self._device(like))
        x = self._f64(x)
        return x if tuple(x.shape) == (size,) else x.expand(size).clone()

    @staticmethod
    def pmax(a, b):
        """Elementwise maximum that propagates NaN (``torch.maximum``, as ``np.maximum``)."""
        if not is_tensor(b):
            return a.clamp(min=b) if not math.isnan(b) else a + b
        if not is_tensor(a):
            return b.clamp(min=a) if not math.isnan(a) else b + a
        return _torch().maximum(a, b)

    @staticmethod
    def pmin(a, b):
        if not is_tensor(b):
            return a.clamp(max=b) if not math.isnan(b) else a + b
        if not is_tensor(a):
            return b.clamp(max=a) if not math.isnan(a) else b + a
        return _torch().minimum(a, b)

    @staticmethod
    def has(mask) -> bool:
        """Whether any row is set: asked on the CPU; on a device, True without a sync (the
        work is done for every row and selected per row)."""
        return not is_tensor(mask) or mask.device.type != "cpu" or bool(mask.any())

    @staticmethod
    def all(mask) -> bool:
        return bool(mask.all()) if is_tensor(mask) else bool(ARRAY.all(mask))

    @staticmethod
    def nonzero(mask) -> list[int]:
        return mask.nonzero().flatten().tolist() if is_tensor(mask) else ARRAY.nonzero(mask)

    def index(self, rows, like=None):
        torch = _torch()
        if is_tensor(rows):
            rows = rows.to(torch.int64)
            return rows if like is None else rows.to(self._device(like))
        return torch.as_tensor(list(rows) if not hasattr(rows, "tolist") else rows.tolist(),
                               dtype=torch.int64, device=self._device(like))

    @staticmethod
    def copy(x):
        return x.clone() if is_tensor(x) else ARRAY.copy(x)

    @staticmethod
    def from_host(x):
        """A numpy array as a CPU tensor on the same memory."""
        return _torch().from_numpy(x)

    @staticmethod
    def columns(a):
        """The columns of a 2-D tensor as the rows of a new contiguous (A, N) tensor (on the
        CPU copied by numpy, whose transposing copy is about 5x torch's there)."""
        if a.device.type == "cpu":
            return _torch().from_numpy(ARRAY.columns(a.detach().numpy()))
        return a.T.clone(memory_format=_torch().contiguous_format)

    def action(self, action, like=None):
        torch = _torch()
        return torch.as_tensor(action, dtype=torch.float64, device=self._device(like))

    def read(self, channel: str, key, raw, device=None):
        """A batched state value as a tensor view value (positions: three (N,) columns)."""
        torch = _torch()
        dtype = torch.bool if channel == "contact" else torch.float64
        if is_tensor(raw):
            if device is not None and raw.device != torch.device(device):
                arr = raw.to(dtype=dtype, device=device)
            else:
                arr = raw if raw.dtype == dtype else raw.to(dtype)
        else:
            arr = torch.as_tensor(ARRAY.bools(raw) if channel == "contact" else ARRAY.floats(raw),
                                  dtype=dtype, device=device)
        if channel == "pos":
            if tuple(arr.shape[-1:]) != (3,) or arr.ndim != 2:
                raise ShapeError(f"expected pos of '{key[1]}' of shape (N, 3), found shape "
                                 f"{tuple(arr.shape)}")
            return arr.unbind(1)
        if arr.ndim != 1:
            raise ShapeError(f"expected {channel} of {', '.join(key[1:])} as an (N,) array, "
                             f"found shape {tuple(arr.shape)}")
        return arr

    @staticmethod
    def length(value) -> int:
        return int(value.shape[0]) if is_tensor(value) else ARRAY.length(value)

    def take(self, x, index):
        if is_tensor(x):
            return x[index.to(x.device) if is_tensor(index) else index]
        return self.read_any(x)[index]

    @staticmethod
    def read_any(x):
        torch = _torch()
        return x if is_tensor(x) else torch.as_tensor(x)

    def merged(self, old, new, rows):
        old, new = self.read_any(old), self.read_any(new).to(old.device)
        out = old.clone()
        rows = self.index(rows, old)
        out[rows] = new[rows].to(out.dtype)
        return out


def _isnan(x):
    return x.isnan() if is_tensor(x) else math.isnan(x)


def _dtype_of(value):
    torch = _torch()
    kind = getattr(value, "dtype", None)
    if kind is not None and kind.kind == "b":
        return torch.bool
    if kind is not None and kind.kind in "iu":
        return torch.int64
    return torch.float64


TORCH = _Torch()
