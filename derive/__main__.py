"""``python -m derive [--out DIR] [--check]``: rebuild generated/ stage by stage (derive/pipeline.py).

``python -m derive system FILE --out DIR``: a user's own system (derive/systems/user.py).

--out DIR   write into DIR instead of generated/ (used by --check)
--check     regenerate into a temporary folder and fail, naming the files, when
            anything differs from generated/ (``make check-generated``)
"""

from __future__ import annotations

import argparse
import filecmp
import sys
import tempfile
from pathlib import Path

from derive.pipeline import generate

ROOT = Path(__file__).resolve().parent.parent


def _compare_dirs(a: Path, b: Path) -> list[str]:
    files_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    files_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    bad = sorted(str(p) + " (missing)" for p in files_a - files_b)
    bad += sorted(str(p) + " (not generated)" for p in files_b - files_a)
    bad += sorted(str(p) for p in files_a & files_b if not filecmp.cmp(a / p, b / p, shallow=False))
    return bad


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["system"]:  # python -m derive system FILE --out DIR: a user's own system
        from derive.systems.user import main as system_main

        return system_main(argv[1:])
    p = argparse.ArgumentParser(prog="python -m derive", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "generated")
    p.add_argument("--check", action="store_true")
    args = p.parse_args(argv)
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            generate(Path(tmp))
            bad = _compare_dirs(Path(tmp), ROOT / "generated")
        if bad:
            print("generated/ is stale; these files differ from a fresh `make generate`:",
                  file=sys.stderr)
            for b in bad:
                print(f"  generated/{b}", file=sys.stderr)
            return 1
        print("generated/ is up to date")
        return 0
    generate(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
