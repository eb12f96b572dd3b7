"""Shared fixtures: the built CLI, the Blender data set (skipped visibly when absent, an error under
CI, like PF_REQUIRE_DATA in the C++ tests), temporary folders."""
import os
import pathlib
import shutil
import subprocess

import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("PROBEFIELD_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))


def in_ci():
    """Under CI (CI set, non-empty, and not "false"/"0"; services set "true", "1", a name...), a test
    that would skip for want of something fails instead, like testing::in_ci() in the C++ tests."""
    v = os.environ.get("CI", "")
    return v != "" and v.lower() not in ("false", "0")


def skip_or_fail(reason):
    """Skips with a visible reason, or fails under CI: nothing the suite needs may go missing silently."""
    if in_ci():
        pytest.fail(f"under CI: {reason}")
    pytest.skip(reason)


def data_dir():
    env = os.environ.get("PROBEFIELD_DATA")
    return pathlib.Path(env) if env else SOURCE_DIR / ".." / "shared" / "data"


def require_data(sub):
    d = data_dir() / sub
    if not d.exists():
        skip_or_fail(f"test data not found (set PROBEFIELD_DATA): skipping, needs {sub}")
    return d


@pytest.fixture
def two_lights():
    return require_data("two_lights")


@pytest.fixture(scope="session")
def cli():
    exe = os.environ.get("PROBEFIELD_CLI") or shutil.which("probefield")
    if not exe:
        pytest.fail("PROBEFIELD_CLI is not set and probefield is not on PATH (run the tests through ctest)")
    return exe


@pytest.fixture(scope="session")
def run_cli(cli):
    def run(*args, check=True):
        r = subprocess.run([cli, *map(str, args)], capture_output=True, text=True)
        if check and r.returncode != 0:
            raise AssertionError(f"probefield {' '.join(map(str, args))} failed ({r.returncode}): {r.stderr}")
        return r
    return run


def read_exr(path):
    import numpy as np
    import OpenImageIO as oiio
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    pixels = inp.read_image(0, 0, 0, 3, "float")
    inp.close()
    return np.asarray(pixels, dtype=np.float32)


@pytest.fixture(scope="session")
def two_lights_pfield(tmp_path_factory, cli):
    """two_lights built once by the CLI (`probefield build`), shared by the tests that need a .pfield."""
    d = require_data("two_lights")
    out = tmp_path_factory.mktemp("pfield") / "two_lights.pfield"
    r = subprocess.run([cli, "-q", "build", d / "manifest.json", "-o", out], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out
