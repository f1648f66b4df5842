"""What :func:`spinup_lite.utils.run_utils.call_experiment` runs in a fresh Python process.

    python -m spinup_lite.utils.run_entrypoint [--num_cpu N] ENCODED_THUNK

``ENCODED_THUNK`` is a function without arguments, serialized with cloudpickle, compressed with zlib and
written in URL-safe base64. With ``--num_cpu N > 1`` this command first re-launches itself as N processes
linked by torch.distributed (:func:`spinup_lite.utils.parallel.fork`); every one of them then runs the thunk.

Exit codes: 0 when the thunk returns, 2 after a :class:`~spinup_lite.utils.errors.UserError` (printed as one
line), 1 with the full traceback for any other exception - that is a bug worth seeing in full.
"""
import argparse
import base64
import os.path as osp
import sys
import zlib

# `parallel.fork` re-launches this file as a script, which would put spinup_lite/utils/ first on sys.path,
# where its modules (plot.py, errors.py, ...) could hide top-level modules of the same name.
if sys.path and osp.abspath(sys.path[0] or ".") == osp.dirname(osp.abspath(__file__)):
    sys.path.pop(0)


def decode_thunk(encoded):
    """Inverse of ``run_utils._encode_thunk``: the function that was serialized."""
    import cloudpickle

    return cloudpickle.loads(zlib.decompress(base64.urlsafe_b64decode(encoded.encode("ascii"))))


def main(argv=None):
    """Run the encoded thunk; returns the exit code (see the module docstring)."""
    parser = argparse.ArgumentParser(prog="python -m spinup_lite.utils.run_entrypoint",
                                     description="Run one experiment serialized by call_experiment.")
    parser.add_argument("--num_cpu", type=int, default=1, help="number of processes (torch.distributed)")
    parser.add_argument("encoded_thunk", help="cloudpickled, zlib-compressed, base64-encoded function")
    args = parser.parse_args(argv)

    from spinup_lite.utils.errors import UserError

    if args.num_cpu > 1:
        from spinup_lite.utils import parallel

        parallel.fork(args.num_cpu)  # the launching process waits here for its copies, then exits

    try:
        thunk = decode_thunk(args.encoded_thunk)
    except ModuleNotFoundError as err:
        print("spinup_lite: error: the experiment needs the module %r, which this subprocess cannot import; "
              "define the function in an installed package or in a file next to your script" % err.name,
              file=sys.stderr)
        return 1
    try:
        thunk()
    except UserError as err:
        print("spinup_lite: error: %s" % " ".join(str(err).split()), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
