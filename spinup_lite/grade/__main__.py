"""``python -m spinup_lite.grade FILE [--json OUT]``: grade an exercise file and print the report.

Exit status: 0 at full marks, 1 otherwise, 2 for a usage error (a missing file, an unknown exercise).
"""
import argparse
import sys

from spinup_lite.utils.errors import UserError


def build_parser():
    parser = argparse.ArgumentParser(
        prog="python -m spinup_lite.grade",
        description="Grade an exercise of the spinup-lite course: runs every public and hidden check on your "
                    "file in a separate, limited process and prints what passed, what failed and why.")
    parser.add_argument("file", help="your exercise file, e.g. exercises/problem_set_1/exercise1_1.py")
    parser.add_argument("--json", metavar="OUT", help="also write the report as JSON to OUT")
    parser.add_argument("--seed", type=int, help="seed of the hidden checks' inputs (default: a fresh one)")
    parser.add_argument("--skip-training", action="store_true",
                        help="leave out long training checks (exercise 1.2); the score is then not final")
    parser.add_argument("--time-limit", type=float, help="seconds each check may take (default: per check)")
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    from spinup_lite.grade import grade_file
    try:
        report = grade_file(args.file, seed=args.seed, skip_training=args.skip_training,
                            time_limit=args.time_limit)
    except UserError as exc:
        print("spinup_lite.grade: error: %s" % exc, file=sys.stderr)
        return 2
    print(report.text())
    if args.json:
        report.to_json(args.json)
    return 0 if report.full_marks else 1


if __name__ == "__main__":
    sys.exit(main())
