"""What every subcommand shares: the model, effect and number arguments, the --out check, messages
and exit codes (one parser for SCENE / --set / --out across subcommands)."""

from __future__ import annotations

import argparse
import difflib
import math
import os
from pathlib import Path
from typing import Any, TextIO

from flexbeam.errors import OptionError
from flexbeam.runtime.model import parse_effects  # noqa: F401 (the --effects parser)

#: The six physical effects (SPEC §4) accepted by --effects.
EFFECTS = ("axial", "inertial", "centrifugal", "coriolis", "foreshortening", "rotary", "relief")
#: Model presets accepted by --model ("auto": let flexbeam.advise pick the effects).
MODELS = ("Un", "Z", "Sz", "F", "FR", "auto")
#: Integrators accepted by --method (flexbeam.METHODS; a test checks that they agree).
METHODS = ("DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA")

EXIT_OK, EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED = 0, 2, 3, 130


class _ArgumentError(Exception):
    """argparse's usage errors, turned into exit code 2 without SystemExit."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _ArgumentError(f"{message}\n(see '{self.prog} --help')")


def _model_arg(text: str) -> str:
    table = {m.lower(): m for m in MODELS}
    key = text.strip().lower()
    if key not in table:
        close = difflib.get_close_matches(text, MODELS, n=1, cutoff=0.5)
        raise argparse.ArgumentTypeError(
            f"{text!r} is not allowed: choose one of {', '.join(MODELS)}"
            + (f"; did you mean {close[0]!r}?" if close else ""))
    return table[key]


def _positive_float(name: str):
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (math.isfinite(v) and v > 0.0):
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: it must be a "
                                             "finite number > 0")
        return v
    return conv


def _count(name: str):
    def conv(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: it must be a "
                                             "whole number >= 0") from None
        if v < 0:
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: it must be a "
                                             "whole number >= 0")
        return v
    return conv


def _err(stream: TextIO, message: str) -> None:
    print(f"flexbeam: error: {message}", file=stream)


def _note(stream: TextIO, message: str) -> None:
    print(f"flexbeam: {message}", file=stream)


def _fmt_effects(effects: Any) -> str:
    if effects is None:
        return "?"
    if isinstance(effects, str):
        return effects
    items = [str(e) for e in effects]
    items.sort(key=lambda e: (EFFECTS.index(e) if e in EFFECTS else len(EFFECTS), e))
    return ",".join(items) if items else "none"


def _fmt_warning(w: Any) -> str:
    if isinstance(w, dict):
        t = w.get("t")
        msg = str(w.get("message", w))
        return f"t = {t:g} s: {msg}" if isinstance(t, (int, float)) else msg
    return str(w)


def _check_out(path_text: str) -> Path:
    out = Path(path_text)
    if out.suffix.lower() != ".csv":
        raise OptionError(f"--out {path_text!r} is not allowed: give a file name ending in .csv")
    if out.exists() and out.is_dir():
        raise OptionError(f"--out {path_text!r} is a directory; give a file name like run.csv")
    parent = out.parent if str(out.parent) else Path(".")
    if parent.exists() and not parent.is_dir():
        raise OptionError(f"--out {path_text!r}: {str(parent)!r} is not a directory")
    if not parent.exists():
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OptionError(f"--out {path_text!r}: cannot create the directory "
                              f"{str(parent)!r}: {exc.strerror}") from None
    if not os.access(parent, os.W_OK):
        raise OptionError(f"--out {path_text!r}: the directory {str(parent)!r} is not writable")
    # os.access can say yes where writing fails (root on /proc, read-only mounts): try it
    import tempfile

    try:
        fd, probe = tempfile.mkstemp(dir=parent, prefix=f".{out.name}.", suffix=".probe")
    except OSError as exc:
        raise OptionError(f"--out {path_text!r}: the directory {str(parent)!r} does not accept "
                          f"new files (creating a test file there failed: {exc.strerror or exc}); "
                          "choose a writable directory") from None
    os.close(fd)
    os.unlink(probe)
    return out


