"""The content-keyed FMU cache (hardening issue, FMU part): whole-archive checksums checked
before reuse, content keys so different robot files never share a file, file modes, the
read-only mode for ``validate`` and atomic (concurrency-safe) writes."""

from __future__ import annotations

import io
import multiprocessing
import os
import zipfile
from pathlib import Path

import pytest

from plant_models.export import ensure_fmu, export_fmus
from plant_models.fmugen import build_fmu, cache_path, cached_fmu, checksum_path, fmu_content_hash, verify_fmu
from plant_models.fmugen import build as fmugen_build
from plant_models.fmugen.examples import first_order_lag

REPO = Path(__file__).resolve().parents[1]


def replace_member(path: Path, member: str, data: bytes) -> None:
    """Rewrite an FMU with one member replaced (content_hash.txt kept)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(buffer, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, data if item.filename == member else zin.read(item))
    path.write_bytes(buffer.getvalue())


def library(path: Path) -> bytes:
    with zipfile.ZipFile(path) as zf:
        return zf.read(next(n for n in zf.namelist() if n.endswith(".so")))


def test_corrupted_binary_with_kept_hash_is_rebuilt(tmp_path, capsys):
    path = cached_fmu(first_order_lag(), tmp_path)
    good = library(path)
    replace_member(path, "binaries/linux64/FirstOrderLag.so", b"\x7fELF garbage")  # would segfault on load
    assert fmu_content_hash(path) is not None and verify_fmu(path) is False
    assert cached_fmu(first_order_lag(), tmp_path) == path
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not match its recorded checksum" in err[0] and "rebuilding" in err[0]
    assert verify_fmu(path) is True and library(path) == good


def test_swapped_fmu_with_the_old_hash_is_rebuilt(tmp_path, capsys):
    path = cached_fmu(first_order_lag(), tmp_path)
    other = cached_fmu(first_order_lag().with_parameter_start("T", 0.25), tmp_path / "other")
    old_hash = fmu_content_hash(path)
    path.write_bytes(other.read_bytes())
    replace_member(path, "resources/content_hash.txt", (old_hash + "\n").encode())
    assert cached_fmu(first_order_lag(), tmp_path) == path
    assert "does not match its recorded checksum" in capsys.readouterr().err
    with zipfile.ZipFile(path) as zf:
        assert 'start="0.25"' not in zf.read("modelDescription.xml").decode()
    # the explicit-name builder verifies the whole archive the same way
    plain = build_fmu(first_order_lag(), tmp_path / "plain")
    replace_member(plain, "binaries/linux64/FirstOrderLag.so", b"garbage")
    build_fmu(first_order_lag(), tmp_path / "plain")
    assert verify_fmu(plain) is True and "rebuilding" in capsys.readouterr().err


def _robot_copy(tmp_path: Path, name: str, link_mass: float) -> Path:
    text = (REPO / "plant_models/families/cdrm/robots/cdrm8.toml").read_text()
    assert "link_mass = 0.08" in text
    path = tmp_path / name
    path.write_text(text.replace("link_mass = 0.08", f"link_mass = {link_mass}", 1))
    return path


def test_robot_files_with_the_same_name_never_collide(tmp_path):
    cache = tmp_path / "fmus"
    a = ensure_fmu(_robot_copy(tmp_path, "a.toml", 0.08), "joint-torque", cache)["plant"]
    b = ensure_fmu(_robot_copy(tmp_path, "b.toml", 0.09), "joint-torque", cache)["plant"]
    assert a != b and a.name == b.name == "cdrm8_joint_torque.fmu"
    assert verify_fmu(a) and verify_fmu(b) and fmu_content_hash(a) != fmu_content_hash(b)
    mtimes = (a.stat().st_mtime_ns, b.stat().st_mtime_ns)
    assert ensure_fmu(_robot_copy(tmp_path, "a2.toml", 0.08), "joint-torque", cache)["plant"] == a  # same content
    assert (a.stat().st_mtime_ns, b.stat().st_mtime_ns) == mtimes


def test_old_layout_entries_are_ignored(tmp_path):
    old = tmp_path / "FirstOrderLag.fmu"
    old.write_bytes(b"an old-layout entry, in use by someone else")
    path = cached_fmu(first_order_lag(), tmp_path)
    assert path == cache_path(first_order_lag(), tmp_path) and path.parent.parent == tmp_path
    assert old.read_bytes() == b"an old-layout entry, in use by someone else"


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_cache_files_respect_the_umask(tmp_path, umask, mode):
    previous = os.umask(umask)
    try:
        path = cached_fmu(first_order_lag(), tmp_path)
    finally:
        os.umask(previous)
    assert path.stat().st_mode & 0o777 == mode
    assert checksum_path(path).stat().st_mode & 0o777 == mode


def test_read_only_mode_never_writes_into_the_cache(tmp_path):
    cache = tmp_path / "fmus"
    private = cached_fmu(first_order_lag(), cache, write=False)
    assert not cache.exists() and verify_fmu(private) is True
    assert cache not in private.parents and private.name == "FirstOrderLag.fmu"
    built = cached_fmu(first_order_lag(), cache)
    assert cached_fmu(first_order_lag(), cache, write=False) == built  # a valid entry is used
    replace_member(built, "binaries/linux64/FirstOrderLag.so", b"garbage")
    before = built.read_bytes()
    again = cached_fmu(first_order_lag(), cache, write=False)
    assert again != built and verify_fmu(again) is True and built.read_bytes() == before
    from plant_models.catalog import ensure_plant_fmu

    other = tmp_path / "other"
    assert verify_fmu(ensure_plant_fmu("examples/first_order_lag", other, write=False))
    assert not other.exists()


def test_export_reads_without_writing(tmp_path):
    robot = _robot_copy(tmp_path, "r.toml", 0.07)
    cache = tmp_path / "fmus"
    paths = export_fmus(robot, "joint-torque", cache, write=False)["joint-torque"]
    assert not cache.exists() and verify_fmu(paths["plant"])


def _build_in(cache: str) -> str:
    return str(cached_fmu(first_order_lag(), cache))


def test_concurrent_builds_are_safe(tmp_path):
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(4) as pool:
        paths = pool.map(_build_in, [str(tmp_path)] * 8)
    assert len(set(paths)) == 1 and verify_fmu(paths[0]) is True
    leftovers = [p for p in tmp_path.rglob("*") if p.is_file() and p.suffix == ".tmp"]
    assert leftovers == []


def test_an_interrupted_write_leaves_no_entry(tmp_path, monkeypatch):
    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(fmugen_build.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        cached_fmu(first_order_lag(), tmp_path)
    monkeypatch.undo()
    path = cache_path(first_order_lag(), tmp_path)
    assert not path.exists() and [p for p in tmp_path.rglob("*") if p.is_file()] == []
    assert verify_fmu(cached_fmu(first_order_lag(), tmp_path)) is True


def test_validate_never_writes_into_the_fmu_cache(tmp_path):
    """`cdrm-cosim validate` on an experiment whose robot file has values no cached FMU has:
    the FMU is built where validate needs it, and the project's cache gains nothing."""
    from cdrm_cosim import cli
    from plant_models.catalog import FMU_DIR

    robots = Path(__file__).resolve().parents[1] / "plant_models" / "families" / "lcdr" / "robots"
    robot = tmp_path / "lcdr_probe.toml"
    robot.write_text(f'extends = "{robots / "lcdr.toml"}"\n[robot]\nname = "lcdr_probe"\n'
                     f'[inertia]\nmass = {2.0 + os.getpid() % 997 * 1e-6!r}\n')
    experiment = tmp_path / "probe.toml"
    experiment.write_text('[experiment]\nname = "probe"\nduration = 0.01\n'
                          f'[plant]\nrobot = "{robot}"\nfidelity = "ideal-cable"\nperiod = 0.001\n')
    assert cli.main(["validate", str(experiment)]) == 0
    # Other tests running alongside may build their own entries; this robot's name is ours.
    entries = sorted(p.name for p in FMU_DIR.iterdir()) if FMU_DIR.exists() else []
    assert [name for name in entries if name.startswith("lcdr_probe")] == []


def test_another_compiler_builds_into_another_entry(tmp_path, monkeypatch):
    """Binaries are never reused across compilers: a compiler that says another version (a
    real one: gcc behind a wrapper, as after an upgrade) gets its own entry, built by it."""
    wrapper = tmp_path / "bin" / "gcc-next"
    wrapper.parent.mkdir()
    wrapper.write_text('#!/bin/sh\nif [ "$1" = "--version" ]; then echo "gcc (next) 99.0.0"; exit 0; fi\n'
                       f'touch "{tmp_path / "used"}"\nexec gcc "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("PATH", f"{wrapper.parent}{os.pathsep}{os.environ['PATH']}")
    cache = tmp_path / "fmus"
    first = cached_fmu(first_order_lag(), cache)
    assert not (tmp_path / "used").exists()
    other = cached_fmu(first_order_lag(), cache, cc="gcc-next")
    assert (tmp_path / "used").exists()  # built, not taken from gcc's entry
    assert other != first and other.parent.parent == first.parent.parent == cache
    assert other == cache_path(first_order_lag(), cache, cc="gcc-next") and verify_fmu(other)
    assert cached_fmu(first_order_lag(), cache) == first  # gcc's entry still found


def test_prune_removes_the_entries_unused_for_days(tmp_path, capsys):
    """``export-fmus --prune DAYS``: an entry built or reused within DAYS days stays, one
    unused for longer goes, and nothing else in the folder is touched."""
    import time

    from cdrm_cosim import cli
    from plant_models.fmugen.examples import mass_spring_damper

    cache = tmp_path / "fmus"
    reused, unused = cached_fmu(first_order_lag(), cache), cached_fmu(mass_spring_damper(), cache)
    long_ago = time.time() - 40 * 86400
    for fmu in (reused, unused):
        for path in (fmu, checksum_path(fmu)):
            os.utime(path, (long_ago, long_ago))
    foreign = cache / "notes-0123456789abcdef"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("not an FMU entry")
    (cache / "README.md").write_text("kept")
    assert cached_fmu(first_order_lag(), cache) == reused  # reused now: in use again
    assert cli.main(["export-fmus", "--prune", "30", "--out", str(cache)]) == 0
    out = capsys.readouterr().out
    assert f"removed {unused.parent}" in out and "pruned 1 entries" in out
    assert not unused.parent.exists() and verify_fmu(reused)
    assert (foreign / "notes.txt").is_file() and (cache / "README.md").is_file()
    assert cli.main(["export-fmus", "--prune", "0", "--out", str(cache)]) == 0  # 0: every entry
    assert not reused.parent.exists() and (foreign / "notes.txt").is_file()
    assert cli.main(["export-fmus", "--prune", "-1", "--out", str(cache)]) == 2


_WAITING_CHILD = """
import sys
from plant_models.fmugen import build, cached_fmu
from plant_models.fmugen.examples import first_order_lag
real_lock, real_archive = build._entry_lock, build._archive_bytes
def announced(path):
    print("waiting", flush=True)
    return real_lock(path)
def counted(*args):
    print("compiled", flush=True)
    return real_archive(*args)
build._entry_lock, build._archive_bytes = announced, counted
print(cached_fmu(first_order_lag(), sys.argv[1]), flush=True)
"""


def test_a_process_waiting_for_an_entry_being_built_reuses_it(tmp_path):
    """Two processes needing one FMU at once (xdist workers, sweep workers) compile it once:
    a child finding no entry waits on the entry's lock, held here while this process builds
    the entry, and then takes the built FMU instead of compiling its own."""
    import subprocess
    import sys

    path = cache_path(first_order_lag(), tmp_path)
    with fmugen_build._entry_lock(path):
        child = subprocess.Popen([sys.executable, "-c", _WAITING_CHILD, str(tmp_path)], stdout=subprocess.PIPE,
                                 text=True, cwd=REPO)
        assert child.stdout.readline() == "waiting\n"  # it found no entry and asks for the lock
        built = fmugen_build._write_fmu(first_order_lag(), fmugen_build.generate(first_order_lag(), 2), path, "gcc")
        before = built.stat().st_mtime_ns
    rest, _ = child.communicate(timeout=120)
    assert child.returncode == 0 and rest.splitlines() == [str(path)]  # no "compiled" line
    assert built.stat().st_mtime_ns == before
