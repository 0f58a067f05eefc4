"""`python -m cli.measure ARGS`: `bakery ARGS` in this process, then its peak memory, for
`bakery bench` (bakery.scenes.bench), which times each setting as a process of its own."""

import os
import sys


def main() -> None:
    """`python -m cli.measure bake ...`: the bakery command in this process, then its own peak
    resident memory (VmHWM: of this program's image only; rusage's peak would include the pages
    of the bench process it was forked from) written to $BAKERY_PEAK_FILE, in KiB."""
    from cli.main import cli

    code = 0
    try:
        cli.main(args=sys.argv[1:], prog_name="bakery", standalone_mode=True)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    try:
        with open("/proc/self/status") as fh:
            hwm = next(line.split()[1] for line in fh if line.startswith("VmHWM:"))
        with open(os.environ["BAKERY_PEAK_FILE"], "w") as fh:
            fh.write(hwm)
    except (OSError, KeyError, StopIteration):
        pass
    sys.exit(code)


if __name__ == "__main__":
    main()
