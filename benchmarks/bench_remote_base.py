"""The base policy served over the openpi protocol vs the local scripted base: steps/s, round trips.

Run: ``python benchmarks/bench_remote_base.py [--task soda_can_disposal] [--episodes 3]
[--train 2048]``

Starts the scripted server (``python -m recospec.vla.scripted_server``) in its own process on
loopback, as a policy server would run, then drives ``--episodes`` full episodes of the task
from its nominal start with each base, no learner: the local ``ScriptedBasePolicy``; and the
served one, with and without camera images (the ``openpi://`` default sends two, rendered
offscreen at 320x240 and resized to 224x224) and with and without pipelining. Prints env steps
per second, the ratio to the local base, the round trip (median, p95), how long the env waited
for replies per step (the simulator's idle time), and the success rate. ``--train N`` also
times residual PPO (the ``cpu`` preset: 2 envs, 512-step rollouts, from the soda task's
``fallen_can_on_table`` state) for N env steps after a 1024-step warm-up, behind each base.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from recospec.fetch.base_policy import ScriptedBasePolicy
from recospec.train.trainer import make_task_env
from recospec.vla.config import parse
from recospec.vla.remote_base import RemoteBasePolicy


def start_server(chunk: int) -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen([sys.executable, "-m", "recospec.vla.scripted_server", "--port", "0",
                             "--chunk", str(chunk)], stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    return proc, int(line.split("127.0.0.1:")[1].split()[0])


def drive(env, base, episodes: int) -> tuple[float, float]:
    steps = successes = 0
    start = time.perf_counter()
    for seed in range(episodes):
        obs, info = env.reset(seed=seed)
        base.reset(seed=seed, info=info)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(base.act(obs)[0])
            steps += 1
            done = terminated or truncated
        successes += bool(info["success"])
    return steps / (time.perf_counter() - start), successes / episodes


def train_rate(base: str, steps: int) -> tuple[float, list]:
    """Residual PPO env steps/s behind ``base`` (after a warm-up), and its envs' round trips."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from recospec.train.config import TrainConfig
    from recospec.train.trainer import build_model, env_factory, load_task_spec

    torch.set_num_threads(1)
    task, failure = "soda_can_disposal", "fallen_can_on_table"
    config = TrainConfig(task=task, failure=failure, variant="M4", steps=steps,
                         tensorboard=False, progress=False)
    spec = load_task_spec(task)
    hp = config.hyperparameters()
    venv = VecNormalize(DummyVecEnv([env_factory(config, spec, i, base)
                                     for i in range(hp["n_envs"])]), gamma=hp["gamma"])
    model = build_model(config, venv, None, "cpu")
    model.learn(1024)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    rate = steps / (time.perf_counter() - start)
    timings = [t for t in venv.env_method("base_timing") if t]
    venv.close()
    return rate, timings


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="soda_can_disposal")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--chunk", type=int, default=8)
    parser.add_argument("--train", type=int, default=0, metavar="STEPS")
    args = parser.parse_args()
    env = make_task_env(args.task, {"sorting_vegetables": 600, "soda_can_disposal": 300,
                                    "toolbox_organization": 400}[args.task])
    proc, port = start_server(args.chunk)
    try:
        local, success = drive(env, ScriptedBasePolicy(args.task, rates={}), args.episodes)
        print(f"{args.task}, {args.episodes} episodes, server chunk {args.chunk}")
        print("| base | images | pipeline | steps/s | vs local | round trip ms (median, p95) "
              "| env waited ms/step | success |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- |")
        print(f"| local scripted | - | - | {local:.0f} | 1.00 | - | - | {success:.2f} |")
        for images in (False, True):
            for pipeline in (False, True):
                doc = {"url": f"ws://127.0.0.1:{port}", "report": False,
                       "chunk": {"pipeline": pipeline}}
                if not images:
                    doc["observation"] = {"images": {}}
                base = RemoteBasePolicy(env.unwrapped, parse(doc, "bench"))
                rate, success = drive(env, base, args.episodes)
                t = base.timing()
                base.close()
                print(f"| openpi loopback | {'2 x 224x224' if images else 'none'} | "
                      f"{'on' if pipeline else 'off'} | {rate:.0f} | {rate / local:.2f} | "
                      f"{t['rtt_ms_median']:.1f}, {t['rtt_ms_p95']:.1f} | "
                      f"{t['wait_ms_per_step']:.2f} | {success:.2f} |")
        if args.train:
            train_table(port, args.train)
    finally:
        proc.terminate()
        proc.wait(10)
        env.close()


def train_table(port: int, steps: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        off = Path(tmp) / "no_pipeline.toml"
        off.write_text(f'url = "ws://127.0.0.1:{port}"\nreport = false\n'
                       "[chunk]\npipeline = false\n")
        blind = Path(tmp) / "no_images.toml"
        blind.write_text(f'url = "ws://127.0.0.1:{port}"\nreport = false\n'
                         "[observation]\nimages = {}\n")
        print(f"\nresidual PPO, cpu preset, {steps} env steps after a 1024-step warm-up")
        print("| base | steps/s | vs local | round trip ms (median) | env waited ms/step |")
        print("| --- | --- | --- | --- | --- |")
        local, _ = train_rate("recospec.train.trainer:scripted_base", steps)
        print(f"| local scripted | {local:.0f} | 1.00 | - | - |")
        for label, base in (("openpi:// (2 images, pipeline on)", f"openpi://127.0.0.1:{port}"),
                            ("2 images, pipeline off", str(off)),
                            ("no images, pipeline on", str(blind))):
            rate, timings = train_rate(base, steps)
            rtt = "/".join(f"{t['rtt_ms_median']:.1f}" for t in timings)
            wait = "/".join(f"{t['wait_ms_per_step']:.2f}" for t in timings)
            print(f"| {label} | {rate:.0f} | {rate / local:.2f} | {rtt} | {wait} |")


if __name__ == "__main__":
    main()
