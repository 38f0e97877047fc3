"""swarmpc.core.jit: numba's on-disk cache is invalidated by the modules a function depends on.

numba alone keys the cache on the defining file: the stale case is shown first, so the test
fails if it stops being the one :func:`swarmpc.core.jit.njit` fixes.
"""

from __future__ import annotations

import hashlib
import importlib.util
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from swarmpc.core import jit, model

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("numba") is None, reason="numba not installed"
)

MAIN = """
import dep
from swarmpc.core.jit import njit

def read_source():
    return dep.VALUE

read = njit(read_source, depends_on=(dep,) if {depends} else ())
print(read())
"""


def _run(folder):
    done = subprocess.run(
        [sys.executable, "main.py"], cwd=folder, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return int(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("depends", [False, True])
def test_a_changed_dependency_recompiles_only_with_depends_on(tmp_path, depends):
    (tmp_path / "main.py").write_text(textwrap.dedent(MAIN.format(depends=depends)))
    (tmp_path / "dep.py").write_text("VALUE = 1\n")
    assert _run(tmp_path) == 1
    assert list((tmp_path / "__pycache__").glob("main.read_source-*.nbi")), "nothing cached"
    (tmp_path / "dep.py").write_text("VALUE = 22\n")  # main.py itself unchanged
    assert _run(tmp_path) == (22 if depends else 1)  # plain numba: the stale constant


def test_the_stamp_covers_every_dependency():
    def f(x):
        return x + 1.0

    dispatcher = jit.njit(f, depends_on=(model, jit))
    stamp = dispatcher._cache._cache_file._source_stamp
    # numba's own stamp of this file (as plain numba makes it), then the hash of the
    # dependencies, computed here from the files' bytes, independently of source_stamp.
    import numba

    own = numba.njit(cache=True)(f)._cache._cache_file._source_stamp
    expected = hashlib.sha256()
    for path in sorted((Path(model.__file__), Path(jit.__file__))):
        expected.update(path.name.encode() + hashlib.sha256(path.read_bytes()).digest())
    assert stamp == (own, expected.digest())
    assert jit.source_stamp((model,)) != jit.source_stamp((model, jit))
    assert dispatcher(1.0) == 2.0
