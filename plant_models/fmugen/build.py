"""Generate, compile and zip an FMI 2.0 Co-Simulation FMU; content-hash caching."""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path

from .csource import MAGIC_PLACEHOLDER, WRAPPER, all_sources
from .definition import PlantDefinition
from .model_description import GUID_PLACEHOLDER, Layout, model_description_xml

#: Bumped whenever generated code changes meaning; part of the content hash.
GENERATOR_VERSION = "0.2.0"
HASH_RESOURCE = "resources/content_hash.txt"
CFLAGS = ("-O2", "-fPIC", "-shared", "-std=c99", "-fvisibility=hidden")


class FMUBuildError(RuntimeError):
    """Compiling the generated sources failed (message holds the first compiler lines)."""


class CompilerNotFoundError(FMUBuildError):
    """No C compiler on PATH."""


@dataclass(frozen=True)
class GeneratedFMU:
    """Everything that goes into the FMU except the binary."""

    model_identifier: str
    model_description: str
    sources: dict[str, str]
    content_hash: str
    guid: str


def platform_dir() -> tuple[str, str]:
    """FMI 2.0 binaries folder name and shared-library suffix for this host."""
    machine = platform.machine().lower()
    is64 = sys.maxsize > 2**32
    if sys.platform.startswith("linux") and is64 and machine in ("x86_64", "amd64"):
        return "linux64", ".so"
    if sys.platform == "darwin":
        return "darwin64", ".dylib"
    raise FMUBuildError(f"unsupported build platform {sys.platform}/{machine} (only linux64, darwin64)")


def generate(defn: PlantDefinition) -> GeneratedFMU:
    """Generate modelDescription.xml and C sources; compute the content hash.

    The hash is sha256 over the generator version, compiler flags, the XML and every source
    file (with GUID placeholders), so it changes with any change of the
    definition that affects the FMU.  GUID and state magic derive from it.
    """
    lay = Layout(defn)
    xml0 = model_description_xml(defn, lay, GUID_PLACEHOLDER, GENERATOR_VERSION)
    src0 = all_sources(defn, lay, GUID_PLACEHOLDER, MAGIC_PLACEHOLDER)
    h = hashlib.sha256()
    h.update(f"fmugen {GENERATOR_VERSION}\0".encode())
    h.update((" ".join(CFLAGS) + "\0").encode())
    h.update(xml0.encode())
    for name in sorted(src0):
        h.update(f"\0{name}\0".encode())
        h.update(src0[name].encode())
    digest = h.hexdigest()
    guid = "{" + str(uuid.UUID(digest[:32])) + "}"
    magic = "0x" + digest[32:40]

    def subst(text: str) -> str:
        return text.replace(GUID_PLACEHOLDER, guid).replace(MAGIC_PLACEHOLDER, magic)

    return GeneratedFMU(
        model_identifier=defn.name,
        model_description=subst(xml0),
        sources={k: subst(v) for k, v in src0.items()},
        content_hash=digest,
        guid=guid,
    )


def fmu_content_hash(fmu_path: str | os.PathLike) -> str | None:
    """The content hash stored in an FMU built by this generator, or None."""
    try:
        with zipfile.ZipFile(fmu_path) as zf:
            return zf.read(HASH_RESOURCE).decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def compile_sources(sources_dir: Path, output: Path, cc: str = "gcc") -> None:
    """Compile ``sources_dir/fmugen_fmi2.c`` into the shared library ``output``."""
    exe = shutil.which(cc)
    if exe is None:
        raise CompilerNotFoundError(f"C compiler '{cc}' not found on PATH; install gcc to build FMUs")
    output.parent.mkdir(parents=True, exist_ok=True)
    cmd = [exe, *CFLAGS, f"-I{sources_dir}", str(sources_dir / WRAPPER), "-o", str(output), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        head = "\n".join(lines[:15])
        raise FMUBuildError(f"{cc} failed (exit {proc.returncode}) compiling {output.name}:\n{head}")


def build_fmu(defn: PlantDefinition, out_dir: str | os.PathLike, force: bool = False, cc: str = "gcc") -> Path:
    """Build ``<out_dir>/<defn.name>.fmu`` and return its path.

    An existing FMU whose stored content hash equals the freshly generated one
    is reused untouched (unless ``force``).  Raises
    :class:`CompilerNotFoundError` without a compiler and
    :class:`FMUBuildError` when compilation fails.
    """
    out = Path(out_dir)
    fmu_path = out / f"{defn.name}.fmu"
    gen = generate(defn)
    if not force and fmu_path.is_file() and fmu_content_hash(fmu_path) == gen.content_hash:
        return fmu_path
    bindir, suffix = platform_dir()
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"fmugen_{defn.name}_") as tmp:
        root = Path(tmp)
        src = root / "sources"
        src.mkdir()
        for name, text in gen.sources.items():
            (src / name).write_text(text, encoding="utf-8")
        lib_rel = f"binaries/{bindir}/{defn.name}{suffix}"
        compile_sources(src, root / lib_rel, cc)
        files: dict[str, bytes] = {"modelDescription.xml": gen.model_description.encode("utf-8")}
        files[lib_rel] = (root / lib_rel).read_bytes()
        for name in sorted(gen.sources):
            files[f"sources/{name}"] = gen.sources[name].encode("utf-8")
        files[HASH_RESOURCE] = (gen.content_hash + "\n").encode()
        fd, tmp_fmu = tempfile.mkstemp(prefix=f".{defn.name}.", suffix=".fmu.tmp", dir=out)
        os.close(fd)
        try:
            with zipfile.ZipFile(tmp_fmu, "w", zipfile.ZIP_DEFLATED) as zf:
                for arc, data in files.items():
                    info = zipfile.ZipInfo(arc, date_time=(2020, 1, 1, 0, 0, 0))
                    info.compress_type = zipfile.ZIP_DEFLATED
                    info.external_attr = (0o755 if arc == lib_rel else 0o644) << 16
                    zf.writestr(info, data)
            os.replace(tmp_fmu, fmu_path)
        except BaseException:
            if os.path.exists(tmp_fmu):
                os.unlink(tmp_fmu)
            raise
    return fmu_path
