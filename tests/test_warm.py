"""warm_imports: modules imported on a background thread; failures left to the real import."""

import sys

import pytest

from singletrack._warm import warm_imports


def test_imports_in_background(tmp_path, monkeypatch):
    (tmp_path / "st_warm_probe.py").write_text("VALUE = 42\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "st_warm_probe", raising=False)
    t = warm_imports(["st_warm_probe"])
    assert t is not None and t.daemon
    t.join(30)
    assert sys.modules["st_warm_probe"].VALUE == 42
    assert warm_imports(["st_warm_probe", "sys"]) is None   # nothing left to import


def test_failed_import_is_raised_where_imported(tmp_path, monkeypatch):
    (tmp_path / "st_warm_broken.py").write_text("raise RuntimeError('broken on purpose')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    t = warm_imports(["st_warm_broken", "st_warm_missing_module"])
    t.join(30)
    assert "st_warm_broken" not in sys.modules
    with pytest.raises(RuntimeError, match="broken on purpose"):
        import st_warm_broken  # noqa: F401
    with pytest.raises(ModuleNotFoundError):
        import st_warm_missing_module  # noqa: F401
