"""The bad-input corpus: every file under ``tests/data/bad/`` with a ``.expected`` beside it.

Each case runs through the real CLI (in this process, no Ray: a bad input is refused before
anything starts) and must give the exit code and the one ``error:`` line its ``.expected``
file holds (the corpus folder's absolute path written ``{bad}``), on stderr and nothing else
there: no traceback, no second line. Nothing may be written: the run directory is not
created, the working directory stays empty, the corpus is unchanged. How a case runs depends
on its file (see ``tests/data/bad/README.md``):

- ``manifest/*.toml``, ``mesh/*.toml``: ``validate FILE --no-calibrate`` and ``run FILE --out
  OUT`` (both must give the expected line);
- ``bvh/*``, ``gltf/*`` clip files: ``clip-info FILE`` (a ``NAME.anim`` beside the file gives
  the ``#Animation`` to ask for);
- ``args/*.args``: the command line in the file (shell words; ``{bad}`` and ``{out}`` are
  replaced).

``UPDATE_GOLDEN=1 pytest tests/test_bad_inputs.py`` rewrites the ``.expected`` files (then
read every diff).
"""

from __future__ import annotations

import os
import re
import shlex
from pathlib import Path

import pytest

from pipeline.cli import main

BAD = Path(__file__).resolve().parent / "data" / "bad"
CASES = sorted(p for p in BAD.rglob("*") if p.is_file() and
               p.with_name(p.name + ".expected").is_file())
UPDATE = os.environ.get("UPDATE_GOLDEN") == "1"


def commands(case: Path, out: Path) -> list[list[str]]:
    kind = case.parent.name
    if kind in ("manifest", "mesh"):
        return [["validate", str(case), "--no-calibrate"], ["run", str(case), "--out", str(out)]]
    if kind in ("bvh", "gltf"):
        anim = case.with_suffix(".anim")
        suffix = "#" + anim.read_text().strip() if anim.is_file() else ""
        return [["clip-info", str(case) + suffix]]
    text = case.read_text().replace("{bad}", str(BAD)).replace("{out}", str(out))
    return [shlex.split(text)]


def test_the_corpus_is_big_enough():
    kinds = {c.parent.name for c in CASES}
    assert len(CASES) >= 60 and kinds == {"manifest", "mesh", "bvh", "gltf", "args"}, kinds
    assert all(c.with_name(c.name + ".expected").read_text().startswith("exit ") for c in CASES)


def test_every_case_is_in_the_docs_table():
    docs = (Path(__file__).resolve().parent.parent / "docs" / "manifest.md").read_text()
    missing = [str(c.relative_to(BAD)) for c in CASES
               if (f"`{c.name}`" if c.suffix != ".args" else f"| {c.name}: ") not in docs]
    assert not missing, f"add these to the bad-input table in docs/manifest.md: {missing}"


def _listing() -> list[tuple[str, int]]:
    return sorted((str(p), p.stat().st_size) for p in BAD.rglob("*"))


@pytest.mark.parametrize("case", CASES, ids=lambda p: str(p.relative_to(BAD)))
def test_bad_input(case, tmp_path, monkeypatch, capsys):
    expected = case.with_name(case.name + ".expected")
    work, out = tmp_path / "cwd", tmp_path / "out"
    work.mkdir()
    monkeypatch.chdir(work)  # a default run directory (runs/<name>) would land here
    before = _listing()
    results = []
    for argv in commands(case, out):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
        captured = capsys.readouterr()
        results.append((code, captured.err.replace(str(BAD), "{bad}").rstrip("\n")))
        assert not out.exists() and not any(work.iterdir()), "nothing may be written"
    assert _listing() == before, "the corpus is unchanged"
    code, err = results[0]
    got = f"exit {code}\n{err}\n"
    if UPDATE:
        expected.write_text(got)
    want = expected.read_text()
    assert got == want
    for other in results[1:]:
        assert f"exit {other[0]}\n{other[1]}\n" == want, "validate and run say the same"
    assert code in (1, 2) and len(err.splitlines()) == 1 and err.startswith("error: ")
    assert "Traceback" not in err
    # starts with what it is about: a file (in the corpus, or given as --out), a command, or
    # an argument; a manifest's or clip file's error then names the key path or the line
    assert re.match(r"error: (/\S+|\{bad\}/\S+|python -m pipeline( \S+)?|--\S+( '[^']*')?): ",
                    err), err
    if "{bad}/manifest/" in err.split(": ")[0] or "{bad}/mesh/" in err.split(": ")[0]:
        assert len(err.split(": ")) >= 3, "a manifest error names the key path"
    if re.match(r"error: \{bad\}/(bvh|gltf)/", err):
        assert re.match(r"error: \S+: (line \d+|[\w.\[\]' ]+): ", err), "and the line or key"
