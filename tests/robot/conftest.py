"""The robot tests' helper module: the scenario harness of scenarios.py (also run by benchmarks/bench_sim.py)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # --import-mode=importlib: make scenarios importable
