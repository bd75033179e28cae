"""`jaxbearing` console script: subcommands dispatch to one module each.

Errors a user can fix (bad values, unreadable files, failed simulations) print one line,
`jaxbearing <command>: error: ...`, and exit with code 2. Legal but implausible inputs
print `jaxbearing <command>: warning: ...` lines and go on. `JAXBEARING_DEBUG=1` shows the
traceback instead. The console script keeps JAX's compiled programs between runs
(`_persistent_cache`).
"""

import argparse
import os
import sys
import warnings

from . import _diagnose_cmd, _identify_cmd, _reproduce_cmd, _rul_cmd, _simulate_cmd
from ._options import Parser


SUBCOMMANDS = {
    "simulate": _simulate_cmd,
    "diagnose": _diagnose_cmd,
    "identify": _identify_cmd,
    "rul": _rul_cmd,
    "reproduce": _reproduce_cmd,
}


def build_parser() -> Parser:
    from importlib.metadata import PackageNotFoundError, version

    try:
        installed = version("jaxbearing")
    except PackageNotFoundError:  # run from a source tree that is not installed
        installed = "(not installed)"
    parser = Parser(prog="jaxbearing", description="Differentiable bearing physics in JAX.")
    parser.add_argument("--version", action="version", version=f"jaxbearing {installed}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name, module in SUBCOMMANDS.items():
        module.add_arguments(sub.add_parser(  # argparse %-formats help, not description
            name, help=module.HELP.replace("%", "%%"), description=module.HELP,
            epilog=getattr(module, "EPILOG", None),
            formatter_class=argparse.RawDescriptionHelpFormatter))
    return parser


def _message(err: BaseException) -> str:
    if isinstance(err, MemoryError) or "RESOURCE_EXHAUSTED" in str(err):
        return ("out of memory: the run is too large for this machine (shorter --duration, "
                "fewer --samples/--chains or --particles)")
    if isinstance(err, OSError) and err.strerror:  # "[Errno 2] ..." -> "x.json: No such file"
        where = f"{err.filename}: " if err.filename else ""
        return f"{where}{err.strerror.lower()}"
    lines = str(err).strip().splitlines()
    return lines[0] if lines else type(err).__name__


def _persistent_cache(jax) -> None:
    """JAX's persistent compilation cache for the console script, so that a command run
    again on records of the same shape skips XLA's compilation: `$JAXBEARING_CACHE`, else
    `$XDG_CACHE_HOME/jaxbearing/jax` (`~/.cache/jaxbearing/jax`); `JAXBEARING_CACHE=off`
    turns it off, and `$JAX_COMPILATION_CACHE_DIR`, where set, is JAX's own choice and
    left alone. An unwritable folder leaves the cache off."""
    where = os.environ.get("JAXBEARING_CACHE")
    if where == "off" or os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return
    if not where:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                                ".cache")
        where = os.path.join(base, "jaxbearing", "jax")
    try:
        os.makedirs(where, exist_ok=True)
    except OSError:
        return
    jax.config.update("jax_compilation_cache_dir", where)


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args, extra = parser.parse_known_args(argv)
    except SystemExit as done:  # --help (0) or a refused option (2): return, not raise
        return done.code
    if extra:
        print(f"jaxbearing {args.command}: error: unrecognized arguments: {' '.join(extra)}",
              file=sys.stderr)
        return 2
    import jax

    jax.config.update("jax_enable_x64", True)
    if argv is None:  # the console script (not a caller's main([...])): reuse compilations
        _persistent_cache(jax)
    os.environ["MPLBACKEND"] = "Agg"  # figures go to files: no window, headless machines too

    def show_warning(message, category, filename, lineno, file=None, line=None):
        print(f"jaxbearing {args.command}: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show_warning
        warnings.simplefilter("default")
        try:
            return SUBCOMMANDS[args.command].run(args)
        except (ValueError, TypeError, OSError, MemoryError, jax.errors.JaxRuntimeError) as err:
            if os.environ.get("JAXBEARING_DEBUG"):  # developers: the full traceback
                raise
            print(f"jaxbearing {args.command}: error: {_message(err)}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"jaxbearing {args.command}: interrupted (no output was left half-written)",
                  file=sys.stderr)
            return 130
