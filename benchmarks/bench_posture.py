"""Posture prediction speed (a benchmark, not a test): ``python3 benchmarks/bench_posture.py``.

BLAS is pinned to one thread before numpy is imported, so the figures are for one core.
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from harsim_opt.bench import bench_posture  # noqa: E402

if __name__ == "__main__":
    bench_posture()
