"""`make bench`: runs every benchmark module in stride.benchmarks in name order."""

from __future__ import annotations

import importlib
import pkgutil
import sys

from . import benchmarks


def main(argv: list[str] | None = None) -> int:
    only = set(argv if argv is not None else sys.argv[1:])
    for info in sorted(pkgutil.iter_modules(benchmarks.__path__), key=lambda i: i.name):
        if only and info.name not in only:
            continue
        module = importlib.import_module(f"{benchmarks.__name__}.{info.name}")
        print(f"== {info.name} ==", flush=True)
        module.run()
        print(flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
