"""``lizard-mj``: a thin command line over the library.

One module per group of commands (:mod:`.theory`, :mod:`.gait`, :mod:`.search`
(optimize), :mod:`.sweep`, :mod:`.reproduce`, :mod:`.render`, :mod:`.crosscheck`,
:mod:`.learn`), each adding its parsers and mapping its
commands to functions that parse, check and call the library. Every error in the input comes
out as one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from pathlib import Path

from lizard_mj import interrupts
from lizard_mj.cli import crosscheck, gait, learn, render, reproduce, search, sweep, theory
from lizard_mj.cli.common import Parser
from lizard_mj.errors import LizardInputError, as_flags
from lizard_mj.interrupts import Interrupted

#: Command modules, in the order ``--help`` lists their commands.
MODULES = (theory, gait, search, sweep, reproduce, render, crosscheck, learn)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``lizard-mj``."""
    p = Parser(
        prog="lizard-mj",
        description="MuJoCo testbed for the biomechanics of bipedal running lizards "
        "(Kim, Kim, Park & Seo, PLOS ONE 2020).",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in MODULES:
        mod.add_parsers(sub)
    return p


def _outputs(args) -> list[tuple[str, object]]:
    """What the command writes: ("folder", path) or ("file", path), owned while it runs.

    Raises:
        LizardInputError: two of them are the same path (``--docs`` as ``--out``).
    """
    if args.command == "render":
        return [("file", args.out)]
    if args.command == "evaluate":
        return [] if args.json is None else [("file", args.json)]
    out = [("folder", args.out, "--out")]
    if getattr(args, "video", None) is not None:
        out.append(("file", args.video, "--video"))
    if getattr(args, "docs", None) is not None:
        out.append(("folder", args.docs, "--docs"))
    seen: dict = {}
    for _, path, flag in out:
        key = Path(path).resolve()
        if key in seen:
            raise LizardInputError(
                f"{flag} {path} is the same as {seen[key]}: give each output a place of its own"
            )
        seen[key] = f"{flag} {path}"
    return [(kind, path) for kind, path, _ in out]


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lizard-mj`` console script."""
    parser = build_parser()
    try:  # --help and bad flags need no MuJoCo (nor a GL backend)
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a bad flag (2, its one line already printed)
        return int(exc.code or 0)
    try:  # MuJoCo opens the MUJOCO_GL backend's library when it is imported
        import mujoco  # noqa: F401
    except Exception as exc:
        from lizard_mj.render import gl_help

        print(f"lizard-mj: error: {gl_help(exc)}", file=sys.stderr)
        return 2
    # MuJoCo prints its warnings (and appends them to MUJOCO_LOG.TXT in the working folder);
    # the simulators count them per run and stop with one clear line, so keep them quiet here.
    from lizard_mj.mjutil import quiet_mujoco
    from lizard_mj.outputs import os_error
    from lizard_mj.ownership import owned_file, owned_folder

    quiet_mujoco()
    commands = {name: fn for mod in MODULES for name, fn in mod.COMMANDS.items()}
    main_thread = threading.current_thread() is threading.main_thread()
    interrupts.forget_termination()
    previous = signal.signal(signal.SIGTERM, interrupts.on_sigterm) if main_thread else None
    try:
        with contextlib.ExitStack() as stack:
            # One run owns its outputs: a second run into them stops here, before any work.
            for kind, path in _outputs(args):
                stack.enter_context((owned_folder if kind == "folder" else owned_file)(path))
            return commands[args.command](args)
    except Interrupted as exc:
        print(f"lizard-mj: interrupted: {as_flags(str(exc))}", file=sys.stderr)
        return 130
    except interrupts.Terminated:
        print(
            "lizard-mj: terminated (SIGTERM); finished results are kept, staged files removed",
            file=sys.stderr,
        )
        return 143
    except LizardInputError as exc:
        print(f"lizard-mj: error: {as_flags(str(exc))}", file=sys.stderr)
        return 2
    except MemoryError:
        print(
            "lizard-mj: error: out of memory: use a larger --timestep, fewer periods, fewer "
            "workers or a smaller grid",
            file=sys.stderr,
        )
        return 2
    except OSError as exc:  # a full disk, a folder that went away, ...
        msg = as_flags(str(os_error(exc, exc.filename or "the results")))
        print(f"lizard-mj: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "lizard-mj: interrupted; finished results are kept (sweeps: rerun with --resume)",
            file=sys.stderr,
        )
        return 130
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
