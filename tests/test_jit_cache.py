"""The compiled kernels' disk cache is never stale (armcontrol._jit).

Numba keys a cached function by its own file only; a function calling a kernel of another
file would keep machine code built against the old kernel. These tests show that hazard with
plain ``numba.njit(cache=True)`` and that :func:`armcontrol._jit.njit` removes it, and check
that every compiled function of the package uses it and that every file it compiles from is
part of the digest.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path

import numba
import pytest

import armcontrol
from armcontrol import _jit

CALLEE = "{imports}\n\n\n@{decorator}\ndef f(x):\n    return x + {shift}\n"
CALLER = "{imports}\nfrom .a import f\n\n\n@{decorator}\ndef g(x):\n    return 2.0 * f(x)\n"


def _package(root: Path, decorator: str, shift: float) -> None:
    """A two-file package: ``b.g`` calls the compiled ``a.f`` of another file."""
    pkg = root / "pkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("", encoding="utf-8")
    imports, dec = decorator
    text = CALLEE.format(imports=imports, decorator=dec, shift=shift)
    (pkg / "a.py").write_text(text, encoding="utf-8")
    (pkg / "b.py").write_text(CALLER.format(imports=imports, decorator=dec), encoding="utf-8")


def _g_of_one(root: Path, digest_files: bool) -> float:
    """``g(1.0)`` in a fresh interpreter, which loads whatever the cache holds."""
    setup = (
        "from pathlib import Path\n"
        "import armcontrol._jit as jit\n"
        f"jit._PACKAGE = Path({str(root / 'pkg')!r})\n"
        "jit.KERNEL_SOURCES = ('a.py', 'b.py')\n"
        "jit._DIGEST = None\n"
        if digest_files
        else ""
    )
    code = setup + "from pkg.b import g\nprint(repr(g(1.0)))\n"
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return float(out.stdout.strip())


@pytest.mark.parametrize(
    ("decorator", "digest_files", "stale"),
    [
        (("import numba", "numba.njit(cache=True)"), False, True),  # Numba's own cache
        (("from armcontrol._jit import njit", "njit()"), True, False),
    ],
    ids=["numba-cache", "armcontrol-cache"],
)
def test_a_change_to_a_called_kernel_is_compiled_again(
    tmp_path: Path, decorator: tuple[str, str], digest_files: bool, stale: bool
) -> None:
    _package(tmp_path, decorator, 1.0)
    assert _g_of_one(tmp_path, digest_files) == 4.0  # compiled and cached
    _package(tmp_path, decorator, 100.0)  # only the callee's file changes
    expected = 4.0 if stale else 202.0
    assert _g_of_one(tmp_path, digest_files) == expected


def test_the_cache_is_used_when_nothing_changed(tmp_path: Path) -> None:
    _package(tmp_path, ("from armcontrol._jit import njit", "njit()"), 1.0)
    assert _g_of_one(tmp_path, True) == 4.0
    assert len(list((tmp_path / "pkg" / "__pycache__").glob("*.nbi"))) == 2  # f and g
    stamps = {p: p.stat().st_mtime_ns for p in (tmp_path / "pkg" / "__pycache__").glob("*")}
    assert _g_of_one(tmp_path, True) == 4.0
    # a hit reads the cache and writes nothing
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps


def test_njit_refuses_a_cache_option() -> None:
    with pytest.raises(TypeError, match="do not pass cache"):
        _jit.njit(cache=False)


def _modules() -> list[object]:
    names = [m.name for m in pkgutil.walk_packages(armcontrol.__path__, "armcontrol.")]
    return [importlib.import_module(n) for n in names]


def _dispatchers() -> dict[str, numba.core.registry.CPUDispatcher]:
    found = {}
    for module in _modules():
        for name, obj in vars(module).items():
            if isinstance(obj, numba.core.registry.CPUDispatcher) and obj.py_func.__module__ == (
                module.__name__  # type: ignore[attr-defined]
            ):
                found[f"{obj.py_func.__module__}.{name}"] = obj
    return found


def _rel(module_name: str) -> str:
    return module_name.removeprefix("armcontrol.").replace(".", "/") + ".py"


def test_every_compiled_function_uses_the_digest_cache() -> None:
    dispatchers = _dispatchers()
    assert len(dispatchers) >= 40
    for name, dispatcher in dispatchers.items():
        assert isinstance(dispatcher._cache, _jit._KernelsFunctionCache), name
        assert _rel(dispatcher.py_func.__module__) in _jit.KERNEL_SOURCES, name


def _imported_from(module_file: Path) -> dict[str, str]:
    """Names a module imports from other armcontrol modules -> the relative file they come from."""
    package = module_file.parent.relative_to(Path(armcontrol.__file__).parent).parts
    found = {}
    for node in ast.walk(ast.parse(module_file.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level > 0 and node.module:
            base = package[: len(package) - (node.level - 1)]
            rel = "/".join((*base, *node.module.split("."))) + ".py"
            for alias in node.names:
                found[alias.asname or alias.name] = rel
    return found


def _global_names(code: object) -> set[str]:
    names = set(code.co_names)  # type: ignore[attr-defined]
    for const in code.co_consts:  # type: ignore[attr-defined]
        if hasattr(const, "co_names"):
            names |= _global_names(const)
    return names


def test_every_file_a_kernel_takes_code_or_constants_from_is_in_the_digest() -> None:
    """Numba freezes the globals a compiled function reads (numbers, arrays, tuples) and
    compiles the functions it calls into it: each of those must come from a digested file."""
    root = Path(armcontrol.__file__).parent
    for name, dispatcher in _dispatchers().items():
        func = dispatcher.py_func
        imports = _imported_from(root / _rel(func.__module__))
        for global_name in _global_names(func.__code__):
            value = func.__globals__.get(global_name)
            if global_name not in imports or value is None:
                continue  # defined in the kernel file itself, or a builtin
            if isinstance(value, type(sys)):
                continue  # a module: numba, math, np
            assert imports[global_name] in _jit.KERNEL_SOURCES, (name, global_name)


def test_the_digest_covers_the_listed_files_and_changes_with_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for rel in _jit.KERNEL_SOURCES:
        assert (Path(armcontrol.__file__).parent / rel).is_file(), rel
    monkeypatch.setattr(_jit, "_PACKAGE", tmp_path)
    monkeypatch.setattr(_jit, "KERNEL_SOURCES", ("x.py", "y.py"))
    monkeypatch.setattr(_jit, "_DIGEST", None)
    (tmp_path / "x.py").write_text("a = 1\n", encoding="utf-8")
    (tmp_path / "y.py").write_text("b = 2\n", encoding="utf-8")
    first = _jit.kernels_digest()
    assert _jit.kernels_digest() == first
    (tmp_path / "y.py").write_text("b = 3\n", encoding="utf-8")
    assert _jit.kernels_digest() != first
