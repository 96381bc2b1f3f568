"""Regenerate the Python LCM classes in botlab/msgs/<package>/ from lcmtypes/*.lcm.

Run `python -m botlab.msgs.generate` (or `make lcmtypes`). It uses the lcm-gen that
the lcm wheel ships, so the generated code matches what other MBot tools decode.
`generate_into(dir)` is what the consistency test calls to compare against the tree.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
LCMTYPES = REPO / "lcmtypes"
MSGS = Path(__file__).resolve().parent
PACKAGES = ("mbot_lcm_msgs", "mbot_classic", "botlab_msgs")
OWN_PACKAGES = ("botlab_msgs",)  # botlab's own types (lift, behaviours), in no MBot stack
PREFIX = "botlab.msgs"


def lcm_gen() -> str:
    """Path of the lcm-gen executable installed with the lcm wheel."""
    found = shutil.which("lcm-gen", path=sysconfig.get_path("scripts")) or shutil.which("lcm-gen")
    if not found:
        raise FileNotFoundError("lcm-gen not found: install the lcm wheel (pip install lcm)")
    return found


def generate_into(out: Path) -> Path:
    """Run lcm-gen on every .lcm file; return the folder holding the generated packages."""
    sources = sorted(str(p) for p in LCMTYPES.glob("*/*.lcm"))
    subprocess.run(
        [lcm_gen(), "--python", "--ppath", str(out), "--package-prefix", PREFIX, *sources],
        check=True,
    )
    return out / Path(*PREFIX.split("."))


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        generated = generate_into(Path(tmp))
        for package in PACKAGES:
            target = MSGS / package
            if target.exists():
                shutil.rmtree(target)
            shutil.copytree(generated / package, target)
            print(f"generated {target.relative_to(REPO)} ({len(list(target.glob('*_t.py')))} types)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
