"""Run every example of this folder; exit 1 if any of them fails (what CI runs).

Run: ``python examples/run_all.py [NAME ...]`` (default: every ``*.py`` but this one, and every
``*.ipynb``; needs ``pip install -e '.[docs]'``). Each script runs in its own process with the
interpreter running this file, and each notebook is executed with nbclient on a fresh kernel;
both run in a temporary folder, so whatever they write stays out of the repository. A
notebook that has stored outputs is refused: examples are committed clean. Prints the wall
time of each example; exits 1 naming the ones that failed.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: Command-line arguments of the scripts that take some (``{out}``: a fresh output folder).
ARGS = {"ur5_move.py": ["--out", "{out}"]}
#: Longest a notebook cell may run, s (the first import in a fresh checkout compiles kernels).
CELL_TIMEOUT = 900


def stored_outputs(path: Path) -> list[int]:
    """Numbers (from 1) of the code cells of notebook ``path`` that store outputs or counts."""
    import nbformat

    notebook = nbformat.read(path, as_version=4)
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    return [
        i for i, cell in enumerate(code, 1) if cell.get("outputs") or cell.get("execution_count")
    ]


def run_notebook(path: Path, workdir: Path) -> None:
    """Execute the notebook at ``path`` in ``workdir``; raises on the first failing cell."""
    import nbformat
    from jupyter_client.manager import KernelManager
    from nbclient import NotebookClient

    dirty = stored_outputs(path)
    if dirty:
        raise RuntimeError(
            f"{path.name}: code cells {dirty} store outputs; clear them before committing"
        )
    notebook = nbformat.read(path, as_version=4)
    # ipykernel's "python3" is this interpreter, whatever kernelspec the file names; it talks
    # over Unix sockets in workdir rather than TCP ports
    kernel = KernelManager(kernel_name="python3", transport="ipc", ip=str(workdir / "kernel"))
    NotebookClient(
        notebook, km=kernel, timeout=CELL_TIMEOUT, resources={"metadata": {"path": str(workdir)}}
    ).execute()


def run_script(path: Path, workdir: Path) -> None:
    """Run the script at ``path`` with this interpreter in ``workdir``; raises if it fails."""
    args = [a.format(out=workdir / "out") for a in ARGS.get(path.name, [])]
    subprocess.run([sys.executable, str(path), *args], cwd=workdir, check=True)


def main(names: list[str]) -> int:
    examples = sorted(p for p in HERE.glob("*.py") if p.name != Path(__file__).name)
    examples += sorted(HERE.glob("*.ipynb"))
    if names:
        unknown = sorted(set(names) - {p.name for p in examples})
        if unknown:
            raise SystemExit(f"unknown examples {unknown}; valid: {[p.name for p in examples]}")
        examples = [p for p in examples if p.name in names]
    failed: list[str] = []
    for path in examples:
        print(f"=== {path.name}", flush=True)
        start = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="armcontrol-example-") as tmp:
            try:
                if path.suffix == ".ipynb":
                    run_notebook(path, Path(tmp))
                else:
                    run_script(path, Path(tmp))
            except Exception as exc:  # report every example, then fail
                failed.append(path.name)
                print(f"FAILED {path.name}: {exc}", flush=True)
        print(f"=== {path.name}: {time.perf_counter() - start:.1f} s", flush=True)
    if failed:
        print(f"{len(failed)} of {len(examples)} examples failed: {', '.join(failed)}")
        return 1
    print(f"all {len(examples)} examples ran")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
