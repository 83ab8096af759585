"""Spine frame solver speed (a benchmark, not a test).

``python3 benchmarks/bench_fem.py [n_postures]``: a clamp-only solve of ``n`` 25-node
spine-like chains (default 10,000), the same with three backrest contacts, and the
relaxation of the modulus.
"""

import sys

from harsim_opt.bench import bench_fem

if __name__ == "__main__":
    bench_fem(int(sys.argv[1]) if len(sys.argv) > 1 else 10_000)
