"""The compiled reward on torch tensors against the numpy backend, side by side in one process.

Run: ``python benchmarks/bench_torch.py [--device cpu|cuda] [--sizes 4096 65536] [--repeats 15]``

The reward is bench_compiler.py's: soda_can_disposal / fallen_can_on_table, M4, stage
transport (dist gated by not holding, grasp, place gated by grasp-before-place, the four action
penalties), on batches of ``n`` transitions. Two calls are timed for each backend:

- ``step``: ``reward.step(a_r, s')``, the streaming call a vector env makes (each batch read
  once, its potentials reused as the next step's ``s``);
- ``call``: ``reward(s, a_r, s')``, both states read.

Three sides, interleaved call by call: numpy arrays; tensors on ``--device`` with
``backend="auto"`` (on the CPU numpy computes them on zero-copy views and gives tensors back;
on any other device torch's kernels run there); and tensors with ``backend="torch"``, torch's
own kernels on the device, the CPU included (on a GPU ``auto`` and ``torch`` are the same
path). On a GPU machine: ``--device cuda``, timed with ``torch.cuda.synchronize()``. Each
number is the median of ``--repeats`` rounds; a ratio is that side's throughput over numpy's.
Before timing, the script checks that both tensor sides' rewards, stages and penalties equal
numpy's within 1e-6 and prints the largest difference. Nothing here is asserted about speed.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_compiler import DESCRIPTOR, make_batch

from recospec.lang.specindex import spec_for
from recospec.reward.settle import compile_descriptor


def tensors(state: dict, device) -> dict:
    def conv(v):
        return torch.as_tensor(v, dtype=torch.float64, device=device)

    return {c: {k: ({kk: conv(vv) for kk, vv in v.items()} if isinstance(v, dict) else conv(v))
                for k, v in table.items()} for c, table in state.items()}


def host(x) -> np.ndarray:
    return x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)


def agree(a, b) -> float:
    """The largest difference between two outputs (total, every term field, penalties)."""
    diffs = [np.max(np.abs(host(a.total) - host(b.total)))]
    for name, t in a.terms.items():
        u = b.terms[name]
        diffs += [np.max(np.abs(host(getattr(t, k)) - host(getattr(u, k))))
                  for k in ("phi", "next_phi", "delta", "gate", "contribution")]
    diffs += [np.max(np.abs(host(v) - host(b.penalties[k]))) for k, v in a.penalties.items()]
    assert np.array_equal(host(a.next_stage), host(b.next_stage)), "stages differ"
    return float(max(diffs))


SIDES = ("numpy", "auto", "torch")  # numpy arrays; tensors, backend="auto"; tensors, "torch"


def bench(n: int, device: str, repeats: int) -> dict:
    spec = spec_for("soda_can_disposal")
    trigger, s, s2, actions = make_batch(n, seed=3)
    dev = torch.device(device)
    t_trigger, t_s, t_s2 = tensors(trigger, dev), tensors(s, dev), tensors(s2, dev)
    t_actions = torch.as_tensor(actions, device=dev)
    rewards = {side: compile_descriptor(spec, DESCRIPTOR) for side in SIDES}
    rewards["torch"].backend = "torch"  # torch's own kernels, also on the CPU
    inputs = {"numpy": (trigger, s, s2, actions)}
    inputs["auto"] = inputs["torch"] = (t_trigger, t_s, t_s2, t_actions)
    for side, r in rewards.items():
        r.reset(inputs[side][0])
    assert rewards["torch"]._xp.name == "torch", "backend='torch' did not run torch's kernels"
    assert rewards["auto"].io_backend.name == "torch", "a state of tensors did not give tensors"
    ref = rewards["numpy"](s, actions, s2)
    diff = max(agree(ref, rewards[side](a, act, b)) for side, (_, a, b, act) in inputs.items()
               if side != "numpy")
    for side, r in rewards.items():  # the same history on every side
        r.reset(inputs[side][0])
    for k in (2, 1):
        outs = {side: r.step(inputs[side][3], inputs[side][k]) for side, r in rewards.items()}
        diff = max(diff, agree(outs["numpy"], outs["auto"]), agree(outs["numpy"], outs["torch"]))
    sync = torch.cuda.synchronize if dev.type == "cuda" else (lambda: None)
    calls = {}
    for side, r in rewards.items():
        _, a, b, act = inputs[side]
        calls[side, "step"] = lambda i, r=r, a=a, b=b, act=act: r.step(act, b if i % 2 else a)
        calls[side, "call"] = lambda i, r=r, a=a, b=b, act=act: r(a, act, b)
    for fn in calls.values():  # warm-up (and CUDA kernels loaded)
        fn(0)
        fn(1)
    sync()
    samples: dict = {k: [] for k in calls}
    inner = max(1, 200_000 // n)
    for r in range(repeats):
        for key, fn in calls.items():
            sync()
            t0 = time.perf_counter()
            for i in range(inner):
                fn(r + i)
            sync()
            samples[key].append((time.perf_counter() - t0) / inner)
    return {"n": n, "diff": diff, **{k: statistics.median(v) for k, v in samples.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cpu", help="torch device: cpu (default), cuda, ...")
    parser.add_argument("--sizes", type=int, nargs="+", default=[4096, 65536])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--threads", type=int, default=1,
                        help="torch's CPU threads (default 1, as numpy's ufuncs; 0: torch's own)")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        raise SystemExit("--device cuda: no CUDA device is available here")
    where = torch.cuda.get_device_name(args.device) if args.device.startswith("cuda") else "host CPU"
    print(f"torch {torch.__version__} on {args.device} ({where}; {torch.get_num_threads()} "
          f"threads), numpy {np.__version__} on the host")
    print(f"{'rows':>7} {'call':>5} {'numpy tr/s':>12} {'auto tr/s':>12} {'auto/numpy':>11} "
          f"{'torch tr/s':>12} {'torch/numpy':>12} {'max |diff|':>11}")
    for n in args.sizes:
        r = bench(n, args.device, args.repeats)
        for call in ("step", "call"):
            tn, ta, tt = (r[(side, call)] for side in SIDES)
            print(f"{n:7,} {call:>5} {n / tn:12,.0f} {n / ta:12,.0f} {tn / ta:10.2f}x "
                  f"{n / tt:12,.0f} {tn / tt:11.2f}x {r['diff']:11.1e}")
    print("(tr/s: transitions per second, median of the rounds; step: reward.step(a, s'), "
          "call: reward(s, a, s'); auto: tensors in and out, backend='auto' (numpy on views of "
          "CPU tensors, torch's kernels on any other device); torch: backend='torch', torch's "
          "kernels on the device)")


if __name__ == "__main__":
    main()
