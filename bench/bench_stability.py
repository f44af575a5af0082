"""Cost of the stability preview the GCS runs on every gain edit: margins_for_params().

    python bench/bench_stability.py [--repeat 20]
"""

from __future__ import annotations

import argparse
import statistics
import time

from autopilot.stability.preview import margins_for_params
from autopilot.vocabulary.params import defaults


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()
    p = defaults()
    margins_for_params(p)  # warm caches and imports
    wall, cpu = [], []
    for i in range(args.repeat):
        trial = p | {"PID_KP": 5.0 + i}
        t0, c0 = time.perf_counter(), time.process_time()
        margins_for_params(trial)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    print(f"margins_for_params (continuous + sampled ROV loop), {args.repeat} runs:")
    print(f"  wall  median {statistics.median(wall) * 1e3:6.1f} ms   max {max(wall) * 1e3:6.1f} ms")
    print(f"  cpu   median {statistics.median(cpu) * 1e3:6.1f} ms   min {min(cpu) * 1e3:6.1f} ms")
    m = margins_for_params(p)
    print(f"  default preset: continuous GM {m.continuous.gm_db:.2f} dB PM {m.continuous.pm_deg:.1f}°, "
          f"sampled at {m.rate_hz:g} Hz GM {m.discrete.gm_db:.2f} dB PM {m.discrete.pm_deg:.1f}°")


if __name__ == "__main__":
    main()
