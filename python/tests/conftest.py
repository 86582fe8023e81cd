"""Shared fixtures. GPU tests take the `gpu` fixture: without an adapter they skip, or
fail under CI=true, as the Rust GPU tests do, so they can never silently stop running."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

import prism

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"


def _ci() -> bool:
    return os.environ.get("CI", "").lower() not in ("", "0", "false")


def _unavailable(reason: str):
    if _ci():
        pytest.fail(f"{reason} (CI is set: GPU and CLI tests must run)")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def gpu() -> str:
    """The adapter's name; the device stays open for the whole session."""
    try:
        return prism.device()
    except prism.GpuError as e:
        _unavailable(f"no GPU adapter: {e}")


@pytest.fixture(scope="session")
def prism_cli() -> Path:
    """The release CLI built by `cargo build --release` (PRISM_BIN, else
    $CARGO_TARGET_DIR/release/prism, else target/release/prism)."""
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    for candidate in (os.environ.get("PRISM_BIN"), target / "release" / "prism"):
        if candidate and Path(candidate).is_file():
            return Path(candidate)
    found = shutil.which("prism")
    if found:
        return Path(found)
    _unavailable("no release prism binary: run `cargo build --release` or set PRISM_BIN")


def run_cli(cli: Path, *args, check=True) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(cli), *map(str, args)], capture_output=True, text=True, check=check, cwd=ROOT
    )
