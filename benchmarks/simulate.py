"""How fast the simulator generates data: 10 users x 10 minutes at 100 Hz (goal: about 1 s).

Users of one session are simulated on one thread per core.

    python benchmarks/simulate.py [--json]

Prints the median of a few repetitions for a 10-user multi-user session and for ten
single-user patrol runs of 10 minutes each; with --json the last line is one JSON object.
Timings on these shared machines are noisy: compare figures from one run.
"""

from __future__ import annotations

import argparse
import json
import time

from coloc_fg.sim import SimConfig, simulate


def _time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return sorted(times)[len(times) // 2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--minutes", type=float, default=10.0)
    args = parser.parse_args()
    duration = 60.0 * args.minutes
    cfg = SimConfig(n_users=10, duration_s=duration)
    simulate("multi_user", SimConfig(n_users=2, duration_s=10.0))  # warm up imports
    multi = _time(lambda: simulate("multi_user", cfg, seed=0), args.repeat)
    single_cfg = SimConfig(duration_s=duration)
    singles = _time(lambda: [simulate("patrol", single_cfg, seed=s) for s in range(10)],
                    args.repeat)
    samples = 10 * int(duration * 100)
    result = {
        "users": 10,
        "minutes": args.minutes,
        "headset_samples": samples,
        "multi_user_10_users_s": round(multi, 3),
        "single_user_10_runs_s": round(singles, 3),
        "samples_per_s_multi_user": round(samples / multi),
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(f"10 users x {args.minutes:g} min at 100 Hz ({samples} headset frames, plus "
              "mocap, controllers, truth)")
        print(f"  one 10-user multi-user session: {multi:.2f} s")
        print(f"  ten single-user patrol runs:    {singles:.2f} s")


if __name__ == "__main__":
    main()
