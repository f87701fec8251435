"""Every code example in README.md and docs/*.md runs (so that no example can rot).

The blocks of each file are taken in order:

* ```` ```python ````: executed; the blocks of one file share one namespace (a block may continue
  the previous one, as in a notebook), in a temporary working directory.
* ```` ```bash ````: each ``flexbeam ...`` line is run as a command (``python -m flexbeam.cli``) in
  the same temporary directory, so ``--out out/x.csv`` lands there; it must exit with 0.
  Install and build lines (``pip``, ``make``, ``python -m pytest`` ...) are skipped; any other
  command fails the test (teach it here or mark the block).
* ```` ```toml ````: a scene file, loaded with ``flexbeam.scenes.load_scene`` (it must validate).

Markers, an HTML comment on the line right before a block (use sparingly):

* ``<!-- not-tested: reason -->``: the block is skipped (the reason is required);
* ``<!-- doc-test: ARGS -->`` before a bash block: ARGS are appended to each ``flexbeam simulate``
  and ``flexbeam crosscheck`` line (e.g. ``--set t_end=5`` to keep the test short);
* ``<!-- doc-test: replace "OLD" "NEW" [replace "OLD2" "NEW2" ...] -->`` before a python block:
  the test runs the block with these substitutions (a shorter run of the same code; each OLD
  must occur in the block, so a marker cannot go stale silently).

New files in docs/ are picked up automatically (glob docs/*.md).

An example that needs an optional extra which is not installed (Exudyn for the cross-check) skips
the rest of its file with the reason: a python block by the ``MissingExtra`` it raises, a
``flexbeam`` command by the extra its subcommand needs (``EXTRA_COMMANDS``).
"""

from __future__ import annotations

import importlib.util
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from flexbeam.errors import MissingExtra

ROOT = Path(__file__).resolve().parents[1]
FILES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))

_FENCE = re.compile(r"^```([A-Za-z0-9_+-]*)\s*$")
_MARKER = re.compile(r"^<!--\s*(not-tested|doc-test)\s*:\s*(.*?)\s*-->\s*$")
#: first words of bash lines that are not examples to run here (installs, builds, the test run)
_SKIP = ("pip", "python -m pip", "make", "python -m pytest", "pytest", "git", "cd", "source",
         ".ci/run", "python -m derive", "python -m flexbeam.bench", "export")

#: subcommands that need an optional extra: subcommand -> (import name, extra)
EXTRA_COMMANDS = {"crosscheck": ("exudyn", "crosscheck")}


@dataclass
class Block:
    path: Path
    line: int  # 1-based line of the opening fence
    lang: str
    code: str
    marker: tuple[str, str] | None

    def where(self) -> str:
        try:
            return f"{self.path.relative_to(ROOT)}:{self.line}"
        except ValueError:  # a file outside the repository (the parser's own test)
            return f"{self.path.name}:{self.line}"


def blocks(path: Path) -> list[Block]:
    """The fenced code blocks of a Markdown file, with the marker comment before each."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out: list[Block] = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        if j == len(lines):
            raise AssertionError(f"{path.name}:{i + 1}: unclosed code fence")
        k = i - 1
        while k >= 0 and not lines[k].strip():
            k -= 1
        mk = _MARKER.match(lines[k].strip()) if k >= 0 else None
        out.append(Block(path, i + 1, m.group(1).lower(), "\n".join(lines[i + 1:j]) + "\n",
                         (mk.group(1), mk.group(2)) if mk else None))
        i = j + 1
    return out


def _commands(code: str) -> list[str]:
    """Logical lines of a bash block (continuations joined, comments and blank lines dropped)."""
    cmds: list[str] = []
    buf = ""
    for raw in code.splitlines():
        line = raw.rstrip()
        if line.endswith("\\"):
            buf += line[:-1] + " "
            continue
        line = (buf + line).strip()
        buf = ""
        if line and not line.startswith("#"):
            cmds.append(line)
    return cmds


def _split(cmd: str) -> list[list[str]]:
    """``a && b`` -> [[a...], [b...]] with shell comments removed."""
    parts = shlex.split(cmd, comments=True)
    out, cur = [], []
    for p in parts:
        if p in ("&&", ";"):
            out.append(cur)
            cur = []
        else:
            cur.append(p)
    out.append(cur)
    return [c for c in out if c]


def _skipped(words: list[str]) -> bool:
    text = " ".join(words)
    return any(text == s or text.startswith(s + " ") for s in _SKIP)


def test_marker_parsing(tmp_path):
    """The parser finds blocks, languages and markers (and an unmarked block has none)."""
    md = tmp_path / "x.md"
    md.write_text("text\n\n<!-- not-tested: needs a GPU -->\n```python\nraise SystemExit\n```\n"
                  "```bash\nflexbeam scenes   # list\npip install x && flexbeam scenes\n```\n"
                  "<!-- doc-test: --set t_end=1 -->\n\n```bash\nflexbeam simulate a --out b.csv\n```\n")
    bs = blocks(md)
    assert [b.lang for b in bs] == ["python", "bash", "bash"]
    assert bs[0].marker == ("not-tested", "needs a GPU") and bs[1].marker is None
    assert bs[2].marker == ("doc-test", "--set t_end=1")
    assert _commands(bs[1].code) == ["flexbeam scenes   # list", "pip install x && flexbeam scenes"]
    assert _split(_commands(bs[1].code)[1]) == [["pip", "install", "x"], ["flexbeam", "scenes"]]
    assert _skipped(["pip", "install", "x"]) and not _skipped(["flexbeam", "scenes"])
    py = Block(md, 1, "python", "run(t_end=20.0, elements=64)\n",
               ("doc-test", 'replace "t_end=20.0" "t_end=2.0" replace "elements=64" "elements=8"'))
    assert _substituted(py) == "run(t_end=2.0, elements=8)\n"
    stale = Block(md, 1, "python", "run()\n", ("doc-test", 'replace "t_end=20.0" "t_end=2.0"'))
    with pytest.raises(AssertionError, match="not in the block"):
        _substituted(stale)


def _env() -> dict:
    env = dict(os.environ)
    env.setdefault("FLEXBEAM_BACKEND", "numpy")
    env["MPLBACKEND"] = "Agg"
    env["FLEXBEAM_PROGRESS"] = "0"
    return env


def _run_bash(block: Block, cwd: Path) -> int:
    extra = shlex.split(block.marker[1]) if block.marker and block.marker[0] == "doc-test" else []
    ran = 0
    for cmd in _commands(block.code):
        for words in _split(cmd):
            if _skipped(words):
                continue
            if words[0] != "flexbeam":
                pytest.fail(f"{block.where()}: {' '.join(words)!r} is neither a flexbeam command "
                            "nor a known install/build line: add it to _SKIP in tests/test_docs.py "
                            "or mark the block <!-- not-tested: reason -->")
            args = words[1:]
            if args and args[0] in EXTRA_COMMANDS:
                module, name = EXTRA_COMMANDS[args[0]]
                if importlib.util.find_spec(module) is None:
                    pytest.skip(f"{block.where()}: `flexbeam {args[0]}` needs the optional extra "
                                f"[{name}] ({module} is not installed)")
            if extra and args and args[0] in ("simulate", "crosscheck"):
                args = args + extra
            proc = subprocess.run([sys.executable, "-m", "flexbeam.cli", *args], cwd=cwd,
                                  env=_env(), capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, (f"{block.where()}: `flexbeam {' '.join(args)}` exited "
                                          f"with {proc.returncode}:\n{proc.stderr[-3000:]}")
            ran += 1
    return ran


def _substituted(block: Block) -> str:
    """The python block's code with the marker's ``replace "OLD" "NEW"`` substitutions."""
    code = block.code
    if not (block.marker and block.marker[0] == "doc-test"):
        return code
    words = shlex.split(block.marker[1])
    if len(words) % 3 or any(w != "replace" for w in words[0::3]):
        pytest.fail(f"{block.where()}: a python block's marker is 'replace \"OLD\" \"NEW\"' ...")
    for old, new in zip(words[1::3], words[2::3]):
        assert old in code, f"{block.where()}: the marker replaces {old!r}, which is not in the block"
        code = code.replace(old, new)
    return code


def _run_toml(block: Block, cwd: Path) -> None:
    import tomllib

    from flexbeam.scenes import load_scene

    doc = tomllib.loads(block.code)
    path = cwd / f"{doc.get('name', 'doc_scene')}.toml"
    path.write_text(block.code, encoding="utf-8")
    load_scene(path)


@pytest.mark.parametrize("path", FILES, ids=[str(p.relative_to(ROOT)) for p in FILES])
def test_doc_examples_run(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict = {"__name__": "__doc_example__"}
    counts = {"python": 0, "bash": 0, "toml": 0}
    for block in blocks(path):
        if block.marker and block.marker[0] == "not-tested":
            assert block.marker[1], f"{block.where()}: not-tested needs a reason"
            continue
        if block.lang == "python":
            code = _substituted(block)
            try:
                exec(compile(code, block.where(), "exec"), namespace)
            except MissingExtra as exc:
                pytest.skip(f"{block.where()} needs the optional extra [{exc.extra}] "
                            f"({exc.module} is not installed): {exc}")
            counts["python"] += 1
        elif block.lang in ("bash", "sh", "console", "shell"):
            counts["bash"] += _run_bash(block, tmp_path)
        elif block.lang == "toml":
            _run_toml(block, tmp_path)
            counts["toml"] += 1
    # nothing to assert for a file without examples; the counts are in the -v output
    print(path.name, counts)
