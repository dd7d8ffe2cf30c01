"""The compile layer: borrowed views, the cache key, lazy compilation, backend choices."""

import os
import subprocess
import sys

import numpy as np
import pytest

from rtdic.errors import BackendError, ParameterError
from rtdic.jit import choose_backend
from rtdic.jit.cache import source_digest
from rtdic.jit.compile import _make_dispatcher, source_modules
from rtdic.views import block, borrowed


def _views(buf, k):
    """``block`` and ``borrowed`` views of a buffer (the same source compiled and plain)."""
    a = block(buf, k, (2, 3))
    b = borrowed(buf)
    a[1, 2] = 7.0
    return a.sum() + b[0]


def test_borrowed_views_compiled_equal_plain_python():
    """On the installed numba the intrinsics give the same views as plain slicing."""
    import rtdic.jit.compile as compile_module

    compile_module._register_sources()
    jitted = _make_dispatcher(_views)
    buf1, buf2 = np.arange(12.0), np.arange(12.0)
    assert jitted(buf1, 3) == _views(buf2, 3)
    np.testing.assert_array_equal(buf1, buf2)


def test_cache_key_changes_with_any_kernel_source(tmp_path, monkeypatch):
    """The cache folder is keyed by the code of every kernel source module, as imported."""
    import importlib

    module = tmp_path / "rtdic_probe_source.py"
    module.write_text("LIMIT = 3\n\n\ndef f(x):\n    return x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    names = (*source_modules(), "rtdic_probe_source")
    probe = importlib.import_module("rtdic_probe_source")
    before = source_digest(names)
    assert before == source_digest(names)
    module.write_text("LIMIT = 3\n\n\ndef f(x):\n    return x + 0\n")
    assert source_digest(names) == before, "an edit not yet imported is not the running code"
    importlib.reload(probe)
    after_code = source_digest(names)
    assert after_code != before
    module.write_text("LIMIT = 4\n\n\ndef f(x):\n    return x + 0\n")
    importlib.reload(probe)
    assert source_digest(names) not in (before, after_code), "constants are frozen in kernels"


def test_cache_key_is_the_same_in_every_process():
    """Two processes compute the same key (no hash seed, no reference counts in it)."""
    code = ("from rtdic.jit.cache import source_digest;"
            "from rtdic.jit.compile import source_modules; print(source_digest(source_modules()))")
    keys = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env={**os.environ, "PYTHONHASHSEED": seed}).stdout
            for seed in ("1", "2")}
    assert len(keys) == 1 and len(next(iter(keys)).strip()) == 16


def test_import_and_check_compile_nothing():
    """``import rtdic`` does not import numba; ``rtdic check`` compiles no kernel."""
    code = ("import sys, rtdic; assert 'numba' not in sys.modules;"
            "from rtdic.cli import main; main(['check', 'configs/paper_contact.yaml']);"
            "from rtdic.jit import KERNELS; assert all(k._dispatcher is None for k in KERNELS)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def test_backend_choice_is_explicit():
    """Unknown names and compiled-where-impossible raise; auto records why it fell back."""
    with pytest.raises(ParameterError, match="unknown backend 'fast'"):
        choose_backend("fast", "plant")
    with pytest.raises(BackendError, match="plant: the compiled backend cannot run this: joint"):
        choose_backend("compiled", "plant", "joint j is continuous")
    auto = choose_backend("auto", "plant", "joint j is continuous")
    assert (auto.used, auto.reason) == ("python", "compiled backend not applicable: joint j is "
                                                   "continuous")
    assert choose_backend("auto", "plant").used == "compiled"


def test_kernel_requires_a_source_module():
    """A kernel can be made only from a function of a kernel source module."""
    with pytest.raises(ValueError, match="is not in a kernel source module"):
        from rtdic.jit import kernel

        kernel(_views)
