"""Shared test configuration: ``@pytest.mark.slow`` studies run only with ``--run-slow``.

The default run (the README's and CI's command) keeps the short version of each study.
"""

import os

import matplotlib
import pytest

matplotlib.use("Agg")


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", default=False,
                     help="also run the long studies marked @pytest.mark.slow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow") or os.environ.get("FAHV_RUN_SLOW") == "1":
        return
    skip = pytest.mark.skip(reason="long study: run with --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
