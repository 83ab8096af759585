"""Whole-evaluation speed (a benchmark, not a test): ``python3 benchmarks/bench_evaluate.py``."""

from harsim_opt.bench import bench_evaluate

if __name__ == "__main__":
    bench_evaluate()
