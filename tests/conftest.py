"""Test-suite wide fixtures and markers: every browser end-to-end test (tests/e2e) is ``slow``.

They drive a real ``anima studio`` subprocess with Chromium, so ``pytest -m "not slow"``
(``make test-fast``) leaves them out; other slow tests carry ``@pytest.mark.slow``
themselves. The end-to-end tests and the studio's (they time frame streams and answers)
are also ``alone``: ``make test`` runs the others two at a time, then these one at a time.
"""

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

import pytest

MJX_CACHE = Path(__file__).parent.parent / ".pytest_cache" / "jax-mjx"

# One persistent cache of compiled code for the whole session, set before JAX is
# imported: the test process and every process it starts (`anima train`, the studio's
# trainers, sweep trials, exports) compile a function once and load it afterwards. A
# training's fixed cost is mostly compilation (a tiny run from the command line: 85 s
# cold, 43 s warm on a busy 2-core machine). Fresh each session, so a run here costs
# what it costs on CI; modules that keep their own cache switch to it and back.
# pytest-xdist's workers inherit it from the process that starts them (``make test``'s
# first pass): one cache for them all, removed by that process at the end.
SESSION_CACHE_VAR = "ANIMA_TESTS_JAX_CACHE"
OWNS_SESSION_CACHE = SESSION_CACHE_VAR not in os.environ
if OWNS_SESSION_CACHE:
    os.environ[SESSION_CACHE_VAR] = tempfile.mkdtemp(prefix="anima-tests-jax-")
SESSION_CACHE = Path(os.environ[SESSION_CACHE_VAR])
SESSION_MIN_COMPILE_S = 1.0
os.environ["JAX_COMPILATION_CACHE_DIR"] = str(SESSION_CACHE)
os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = str(SESSION_MIN_COMPILE_S)


def pytest_sessionfinish(session, exitstatus):
    if OWNS_SESSION_CACHE:
        shutil.rmtree(SESSION_CACHE, ignore_errors=True)

E2E = Path(__file__).parent / "e2e"
# Tests that time the studio's frame streams or its answers: ``alone``, so that ``make
# test`` runs them after the others, one at a time, with no other test taking the cores.
TIMED_MODULES = ("test_studio", "test_play_pool")


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = Path(str(item.fspath))
        if E2E in path.parents:
            item.add_marker(pytest.mark.slow)
        if E2E in path.parents or path.stem.startswith(TIMED_MODULES):
            item.add_marker(pytest.mark.alone)


@pytest.fixture(autouse=True, scope="module")
def _compiled_functions_freed_after_each_module():
    """Every Env and learner jits functions of its own, and JAX keeps each compiled
    executable: over the whole suite they pile up into gigabytes that every garbage
    collection walks, which slows the in-process studio tests' frame streams. Each
    module's are freed when it ends."""
    yield
    import gc

    import jax

    jax.clear_caches()
    gc.collect()


@contextlib.contextmanager
def jax_compilation_cache(directory: Path, min_compile_s: float):
    """JAX's persistent cache of compiled code in ``directory`` while the block runs, the
    session's (:data:`SESSION_CACHE`) after it (JAX reads the setting when its cache first
    initializes: it is reset around the block)."""
    import jax

    try:
        from jax._src.compilation_cache import reset_cache
    except ImportError:  # pragma: no cover - a jax without it: slower, same results
        yield
        return
    jax.config.update("jax_compilation_cache_dir", str(directory))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", min_compile_s)
    reset_cache()
    try:
        yield
    finally:
        jax.config.update("jax_compilation_cache_dir", str(SESSION_CACHE))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", SESSION_MIN_COMPILE_S)
        reset_cache()


@pytest.fixture(scope="module")
def mjx_compilation_cache():
    """MJX's compiled functions on disk, kept between runs and shared by the modules that
    ask for it (a cold run compiles for minutes on a busy CPU; a warm one loads in seconds)."""
    MJX_CACHE.mkdir(parents=True, exist_ok=True)
    with jax_compilation_cache(MJX_CACHE, 1.0):
        yield


@pytest.fixture(scope="module")
def module_compilation_cache(tmp_path_factory):
    """A module whose every train() builds its env and learner afresh shares their compiled
    code on disk, within the module (a ~7 s compile per run becomes ~1 s)."""
    with jax_compilation_cache(tmp_path_factory.mktemp("jax-cache"), 0.0):
        yield

