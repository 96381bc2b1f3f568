"""The generated LCM classes match lcmtypes/ and the MBot stack's fingerprints."""

from __future__ import annotations

import filecmp
from pathlib import Path

import pytest

from botlab.msgs import generate, registry
from conftest import shared_path

# Our type names that carry another name in fingerprints.tsv.
TSV_NAME = {"mbot_encoder_2017_t": "mbot_encoder_t", "occupancy_grid_slam_t": "occupancy_grid_t"}


def test_generated_code_matches_lcmtypes(tmp_path: Path) -> None:
    fresh = generate.generate_into(tmp_path)
    for package in generate.PACKAGES:
        committed = generate.MSGS / package
        cmp = filecmp.dircmp(fresh / package, committed, ignore=["__pycache__"])
        assert not cmp.left_only and not cmp.right_only, f"{package}: run `make lcmtypes`"
        _, mismatch, errors = filecmp.cmpfiles(fresh / package, committed, cmp.common_files, shallow=False)
        assert not mismatch and not errors, f"{package}: {mismatch} differ from lcmtypes/: run `make lcmtypes`"


def _tsv() -> dict[str, set[str]]:
    table: dict[str, set[str]] = {}
    for line in shared_path("spec", "fingerprints.tsv").read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        name, fingerprint, _ = line.split("\t")
        table.setdefault(name, set()).add(fingerprint)
    return table


@pytest.mark.parametrize("package", [p for p in generate.PACKAGES if p not in generate.OWN_PACKAGES])
def test_every_fingerprint_is_the_stacks(package: str) -> None:
    table = _tsv()
    checked = 0
    for lcm_file in sorted((generate.LCMTYPES / package).glob("*.lcm")):
        name = lcm_file.stem
        cls = registry.type_named(f"{package}.{name}")
        expected = table[TSV_NAME.get(name, name)]
        assert cls._get_packed_fingerprint().hex() in expected, name
        checked += 1
    assert checked >= 12


def test_own_types_collide_with_no_stack_type() -> None:
    """botlab's own types (the lift, the behaviours) must never decode as an MBot type, or the reverse."""
    stack = {fp for fps in _tsv().values() for fp in fps}
    own = sorted((generate.LCMTYPES / "botlab_msgs").glob("*.lcm"))
    assert own
    for lcm_file in own:
        cls = registry.type_named(f"botlab_msgs.{lcm_file.stem}")
        assert cls._get_packed_fingerprint().hex() not in stack, lcm_file.stem


def test_every_f24_type_of_compat_is_defined() -> None:
    compat = shared_path("spec", "COMPAT.md").read_text()
    section = compat.split("## LCM types, F24")[1].split("## LCM types, W20")[0]
    names = {row.split("|")[1].strip() for row in section.splitlines() if row.startswith("| ") and "_t" in row}
    defined = {p.stem for p in (generate.LCMTYPES / "mbot_lcm_msgs").glob("*.lcm")}
    assert names and names <= defined, names - defined


def test_registry_prefers_f24_on_shared_fingerprint() -> None:
    from botlab.msgs.mbot_classic import odometry_t
    from botlab.msgs.mbot_lcm_msgs import pose2D_t

    data = _odometry_bytes(odometry_t)
    msg = registry.decode(data)
    assert isinstance(msg, pose2D_t) and msg.utime == 5 and msg.x == 1.0
    assert registry.decode(b"\x00" * 8 + b"junk") is None


def _odometry_bytes(cls) -> bytes:
    msg = cls()
    msg.utime, msg.x, msg.y, msg.theta = 5, 1.0, 2.0, 0.5
    return msg.encode()
