"""python -m hil: the HIL harness command line (list, run, demo, bench)."""
import sys


def main() -> int:
    print("hil: the virtual rig and scenarios have not landed yet (issue: virtual rig, HIL harness"
          " and scenarios). `make demo` will start the virtual rig in lock-step, move the"
          " full-scale frame between two points with the planner in the loop, print the final"
          " error and timing, and write the trajectory plot.", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
