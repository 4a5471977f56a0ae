"""Bounded per-process caches (app.sim.cache): a worker swept over many shapes keeps a bounded set
of built solvers, not every one it ever built."""

import json
import os
import subprocess
import sys

import pytest

from app.sim.cache import LIMIT

# 200 distinct shapes (pmpc.Np x pmpc.Nc), each a new set of kinematic MPC problems, run in one
# process with graphs in CasADi's virtual machine (UUV_NO_COMPILE: no compiler in the loop); the
# resident memory after the 20th run and after the 200th, and the cache's entries at the end.
SWEEP = """
import json, os
from app.config.loader import load_config
from app.sim.cache import CACHE
from app.simulate import simulate

def resident_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20

shapes = [(Np, Nc) for Np in range(5, 45) for Nc in range(1, 6)]
marks = []
for i, (Np, Nc) in enumerate(shapes):
    run = simulate(load_config("case2", {"duration": 0.02, "pmpc.Np": Np, "pmpc.Nc": Nc, "solver.fused": "off"}))
    assert run.status == "succeeded", run.reason
    if i + 1 in (20, len(shapes)):
        marks.append(resident_mb())
print("SWEEP " + json.dumps({"shapes": len(shapes), "mb": marks, "entries": len(CACHE)}))
"""
GROWTH_MB = 20  # resident growth allowed from the 20th run to the 200th (about 5 MB measured)


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="reads resident memory from /proc")
def test_two_hundred_distinct_configs_in_one_worker_stay_under_a_memory_bound(tmp_path):
    env = {**os.environ, "UUV_NO_COMPILE": "1", "UUV_CACHE_DIR": str(tmp_path)}
    done = subprocess.run(
        [sys.executable, "-c", SWEEP], check=False, env=env, capture_output=True, text=True, timeout=1200
    )
    assert done.returncode == 0, done.stderr[-2000:]
    line = next(line for line in reversed(done.stdout.splitlines()) if line.startswith("SWEEP "))
    result = json.loads(line.removeprefix("SWEEP "))
    assert result["shapes"] == 200
    assert result["entries"] <= LIMIT, f"{result['entries']} entries kept, more than the bound {LIMIT}"
    after_20, after_200 = result["mb"]
    assert after_200 - after_20 < GROWTH_MB, (
        f"resident memory grew by {after_200 - after_20:.1f} MB over 180 new shapes (bound {GROWTH_MB} MB)"
    )
