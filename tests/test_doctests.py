"""The ``>>>`` examples in the library's docstrings run and show what they claim."""

import doctest
import importlib
import pkgutil

import pytest

import crisp

MODULES = sorted(m.name for m in pkgutil.walk_packages(crisp.__path__, "crisp."))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write here
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
