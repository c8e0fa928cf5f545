"""The test run's thread pin (tests/conftest.py, docs/testing.md "Tolerances"): one BLAS / OpenMP thread in this
process, in the processes the tests start, and in Dask's workers; and the ``numerical`` list names real modules."""

import json
import os
import subprocess
import sys
from pathlib import Path

from threadpoolctl import threadpool_info

from conftest import NUMERICAL

_PROBE = ("import json, numpy, scipy.linalg; from threadpoolctl import threadpool_info; "
          "print(json.dumps([(d['user_api'], d['internal_api'], d['num_threads']) for d in threadpool_info()]))")


def _pools():
    return [(d["user_api"], d["internal_api"], d["num_threads"]) for d in threadpool_info()]


def test_blas_of_this_process_runs_one_thread():
    pools = _pools()
    assert any(api == "blas" for api, _, _ in pools), pools          # numpy's and scipy's BLAS are loaded and seen
    assert all(n == 1 for _, _, n in pools), pools


def test_processes_the_tests_start_inherit_one_thread():
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        assert os.environ[name] == "1", name
    # a fresh interpreter as the CLI tests start one: the variables alone pin it (no threadpoolctl call there)
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    pools = json.loads(proc.stdout)
    assert any(api == "blas" for api, _, _ in pools) and all(n == 1 for _, _, n in pools), pools


def test_dask_workers_run_one_blas_thread(client):
    def probe():
        import numpy  # noqa: F401
        import scipy.linalg  # noqa: F401
        from threadpoolctl import threadpool_info

        return [(d["user_api"], d["num_threads"]) for d in threadpool_info()]

    per_worker = client.run(probe)
    assert len(per_worker) == 2
    for pools in per_worker.values():
        assert any(api == "blas" for api, _ in pools) and all(n == 1 for _, n in pools), per_worker


def test_the_numerical_list_names_modules_of_this_folder():
    here = Path(__file__).parent
    assert NUMERICAL and all((here / f"{m}.py").is_file() for m in NUMERICAL), \
        sorted(m for m in NUMERICAL if not (here / f"{m}.py").is_file())
