"""The criterion's two fast paths, the compiled kernel and numpy, as a parametrised fixture:
library tests that use it run on both (the numpy path stays tested where the kernel is built)."""

import os

import pytest

from cdpr_reconfig_ros.stability import kernel


@pytest.fixture(params=["compiled", "numpy"])
def criterion_path(request, monkeypatch):
    """ "compiled": the kernel (a venv from ``make venv`` has it; missing, the test fails);
    "numpy": the numpy path, as on a machine without the kernel."""
    if request.param == "numpy":
        monkeypatch.setattr(kernel, "library", lambda: None)
    elif os.environ.get(kernel.ENV) == "numpy":
        pytest.skip(f"{kernel.ENV}=numpy")
    elif kernel.library() is None:
        pytest.fail(f"the compiled kernel is not built ({kernel.library_path()}): run make venv")
    return request.param
