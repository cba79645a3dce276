"""The README's examples run as written.

Every fenced block of README.md is one of:
- `bash`: run with `bash -euo pipefail` in an empty temporary folder, with the built `cage`
  first on the PATH and this Python as `CAGE_PYTHON` (`cargo ...` lines run in the clone,
  which they need);
- `python`: all of them, in order, as one script run by this Python (the installed wheel)
  in an empty temporary folder, as a reader pasting them into one session would;
- `sh`: shown, not run; its first line must say why (`# not run by the README test: ...`);
- `toml`: parsed, and a dependency on `cage` must point at a clone;
- `text`: output shown, not run;
- `rust`: compiled and run by `cargo test` (the README is the facade crate's doc), so none
  may be `ignore` or `no_run`.
A block of any other kind fails the test, so a new block is not silently skipped.
"""
import os
import pathlib
import re
import subprocess
import sys
import tomllib

import pytest

from conftest import CAGE_BIN, REPO

README = (REPO / "README.md").read_text()
BLOCK = re.compile(r"^```([^\n]*)\n(.*?)^```\s*$", re.S | re.M)
BLOCKS = [(m.group(1).strip(), m.group(2), README[: m.start()].count("\n") + 1) for m in BLOCK.finditer(README)]
KINDS = {"bash", "python", "sh", "toml", "text", "rust"}


def env_for(tmp: pathlib.Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{pathlib.Path(CAGE_BIN).resolve().parent}{os.pathsep}{env.get('PATH', '')}"
    env["CAGE_PYTHON"] = sys.executable
    env["MPLBACKEND"] = "Agg"
    return env


def test_every_block_is_of_a_known_kind_and_the_two_commands_lead():
    kinds = [k for k, _, _ in BLOCKS]
    unknown = [(k, line) for k, _, line in BLOCKS if k not in KINDS]
    assert not unknown, f"README blocks of no known kind (line numbers): {unknown}"
    assert kinds[:2] == ["bash", "sh"], kinds[:2]
    assert "cargo run --release -p cage-cli -- plan manus-door" in BLOCKS[0][1]
    assert "./scripts/test" in BLOCKS[1][1]
    for k, body, line in BLOCKS:
        if k == "sh":
            assert body.startswith("# not run by the README test: "), f"line {line}: an sh block says why it is not run"
    assert sum(k == "bash" for k in kinds) >= 3 and sum(k == "python" for k in kinds) >= 3
    assert sum(k == "rust" for k in kinds) >= 3


def test_the_toml_blocks_parse_and_point_at_a_clone():
    tomls = [body for k, body, _ in BLOCKS if k == "toml"]
    assert tomls
    for body in tomls:
        t = tomllib.loads(body)
        if "dependencies" in t:
            assert "path" in t["dependencies"]["cage"], t


@pytest.mark.parametrize("index", [i for i, (k, _, _) in enumerate(BLOCKS) if k == "bash"],
                         ids=lambda i: f"line-{BLOCKS[i][2]}")
def test_bash_block_runs(index, tmp_path):
    _, body, line = BLOCKS[index]
    script = f'cargo() {{ (cd "{REPO}" && command cargo "$@"); }}\n' + body
    r = subprocess.run(["bash", "-euo", "pipefail", "-c", script], cwd=tmp_path, env=env_for(tmp_path),
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, f"README block at line {line} failed (rc {r.returncode}):\n{body}\n--- stdout\n{r.stdout[-3000:]}\n--- stderr\n{r.stderr[-3000:]}"


def test_python_blocks_run_as_one_session(tmp_path):
    blocks = [(body, line) for k, body, line in BLOCKS if k == "python"]
    script = "\n".join(f"# --- README line {line}\n{body}" for body, line in blocks)
    (tmp_path / "readme.py").write_text(script)
    r = subprocess.run([sys.executable, "readme.py"], cwd=tmp_path, env=env_for(tmp_path),
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, f"the README's Python failed:\n--- stdout\n{r.stdout[-3000:]}\n--- stderr\n{r.stderr[-4000:]}"
    assert "solved" in r.stdout and "Table" in r.stdout, r.stdout[-2000:]
    # Nothing was written outside the temporary folder: the files are here.
    assert (tmp_path / "plan.json").is_file() and (tmp_path / "plan.rrd").is_file()
    assert (tmp_path / "exp-wam" / "records.jsonl").is_file()


def test_rust_blocks_are_run_by_cargo_test():
    for k, body, line in BLOCKS:
        if k.startswith("rust"):
            assert k == "rust", f"line {line}: a Rust block marked `{k}` would not run"
    src = (REPO / "src" / "lib.rs").read_text()
    assert '#![doc = include_str!("../README.md")]' in src
