"""Run in a fresh venv where only the wheel is installed (scripts/test): the package plans a
bundled scene and validates it, with no Rust toolchain on PATH and no source tree near."""
import json
import pathlib
import shutil
import sys
import tempfile

import cage

expected = sys.argv[1]
assert shutil.which("cargo") is None, "cargo is on PATH: the smoke test must run without a Rust toolchain"
here = pathlib.Path(cage.__file__).resolve().parent
assert "site-packages" in str(here), f"cage imported from {here}, not from the installed wheel"
assert cage.__version__ == expected, (cage.__version__, expected)
assert cage.scenes.root() == here / "assets", cage.scenes.root()
assert "wam-easy" in cage.scenes.names()
scene = cage.scenes.load("wam-easy")
result = cage.plan(scene, planner="discrete")
assert result.solved and result.valid, result.reason
with tempfile.TemporaryDirectory() as d:
    result.save(pathlib.Path(d) / "plan.json")
    written = json.loads((pathlib.Path(d) / "plan.json").read_text())
assert written["cage_version"] == expected, written["cage_version"]
print(f"wheel smoke: cage {cage.__version__} from {here} planned wam-easy: {result.status}, {len(result)} steps, "
      f"valid={result.valid}")
