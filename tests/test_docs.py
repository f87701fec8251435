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
* ``<!-- doc-test: ARGS -->``: ARGS are appended to each ``flexbeam simulate|crosscheck|animate``
  line of a bash block (e.g. ``--set t_end=5`` to keep the test short).

New files in docs/ are picked up automatically (glob docs/*.md).
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))

_FENCE = re.compile(r"^```([A-Za-z0-9_+-]*)\s*$")
_MARKER = re.compile(r"^<!--\s*(not-tested|doc-test)\s*:\s*(.*?)\s*-->\s*$")
#: first words of bash lines that are not examples to run here (installs, builds, the test run)
_SKIP = ("pip", "python -m pip", "make", "python -m pytest", "pytest", "git", "cd", "source",
         ".ci/run", "python -m derive", "python -m flexbeam.bench", "export")


@dataclass
class Block:
    path: Path
    line: int  # 1-based line of the opening fence
    lang: str
    code: str
    marker: tuple[str, str] | None

    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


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
            if extra and args and args[0] in ("simulate", "crosscheck", "animate"):
                args = args + extra
            proc = subprocess.run([sys.executable, "-m", "flexbeam.cli", *args], cwd=cwd,
                                  env=_env(), capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, (f"{block.where()}: `flexbeam {' '.join(args)}` exited "
                                          f"with {proc.returncode}:\n{proc.stderr[-3000:]}")
            ran += 1
    return ran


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
            try:
                exec(compile(block.code, block.where(), "exec"), namespace)
            except ModuleNotFoundError as exc:
                if exc.name in ("exudyn",):
                    pytest.skip(f"{block.where()} needs the optional {exc.name}")
                raise
            counts["python"] += 1
        elif block.lang in ("bash", "sh", "console", "shell"):
            counts["bash"] += _run_bash(block, tmp_path)
        elif block.lang == "toml":
            _run_toml(block, tmp_path)
            counts["toml"] += 1
    # nothing to assert for a file without examples; the counts are in the -v output
    print(path.name, counts)
