"""Fixtures shared by several test modules."""

import pytest


@pytest.fixture(scope="package")
def dask_client():
    """One real LocalCluster of 2 worker processes (the embedded cluster of ``grainmech run``) for all
    the tests of this folder (a package-scoped fixture of a folder without ``__init__.py`` lives for the
    whole run): starting one costs seconds, so the ensemble and store tests share it."""
    from grainmech.runtime.ensembles.cluster import open_client

    with open_client(n_workers=2) as c:
        c.wait_for_workers(2, timeout=60)
        yield c


@pytest.fixture
def client(dask_client):
    """The shared cluster with both workers up (a test may kill one; the nanny restarts it)."""
    dask_client.wait_for_workers(2, timeout=60)
    return dask_client
