"""Generate, compile and zip an FMI 2.0 (default) or 3.0 Co-Simulation FMU; content-hash caching."""

from __future__ import annotations

import atexit
import contextlib
import contextvars
import functools
import hashlib
import io
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path

from . import fmi3
from .csource import MAGIC_PLACEHOLDER, WRAPPER, all_sources
from .definition import DISCRETE, DefinitionError, PlantDefinition
from .model_description import GUID_PLACEHOLDER, Layout, model_description_xml

#: Bumped whenever generated code changes meaning; part of the content hash.
GENERATOR_VERSION = "0.3.0"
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
    fmi_version: int = 2


#: FMI versions :func:`generate` writes
FMI_VERSIONS = (2, 3)


def platform_dir(fmi_version: int = 2) -> tuple[str, str]:
    """The binaries folder name (FMI 2.0 ``linux64``, FMI 3.0 ``x86_64-linux``) and the
    shared-library suffix for this host."""
    machine = platform.machine().lower()
    is64 = sys.maxsize > 2**32
    if sys.platform.startswith("linux") and is64 and machine in ("x86_64", "amd64"):
        return ("linux64" if fmi_version == 2 else "x86_64-linux"), ".so"
    if sys.platform == "darwin":
        return ("darwin64" if fmi_version == 2 else f"{'aarch64' if machine == 'arm64' else 'x86_64'}-darwin"), ".dylib"
    raise FMUBuildError(f"unsupported build platform {sys.platform}/{machine} (only linux64, darwin64)")


def generate(defn: PlantDefinition, fmi_version: int = 2) -> GeneratedFMU:
    """Generate modelDescription.xml and C sources; compute the content hash.

    The hash is sha256 over the generator version, compiler flags, the XML and every source
    file (with GUID placeholders), so it changes with any change of the
    definition that affects the FMU.  GUID (FMI 3.0: the instantiationToken) and state magic
    derive from it.  ``fmi_version=3``: the FMI 3.0 form (:mod:`plant_models.fmugen.fmi3`).
    """
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be one of {FMI_VERSIONS}, got {fmi_version!r}")
    if fmi_version == 3 and defn.integrator == DISCRETE:
        raise DefinitionError(f"{defn.name}: a discrete definition has an FMI 2.0 form only")
    lay = Layout(defn)
    if fmi_version == 2:
        xml0 = model_description_xml(defn, lay, GUID_PLACEHOLDER, GENERATOR_VERSION)
    else:
        xml0 = fmi3.model_description_xml3(defn, lay, GUID_PLACEHOLDER, GENERATOR_VERSION)
    src0 = all_sources(defn, lay, GUID_PLACEHOLDER, MAGIC_PLACEHOLDER, fmi_version)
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
        fmi_version=fmi_version,
    )


def fmu_content_hash(fmu_path: str | os.PathLike) -> str | None:
    """The content hash stored in an FMU built by this generator, or None."""
    try:
        with zipfile.ZipFile(fmu_path) as zf:
            return zf.read(HASH_RESOURCE).decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def compile_sources(sources_dir: Path, output: Path, cc: str = "gcc", wrapper: str = WRAPPER) -> None:
    """Compile ``sources_dir/<wrapper>`` (``fmugen_fmi2.c``, FMI 3.0 ``fmugen_fmi3.c``) into the
    shared library ``output``."""
    exe = shutil.which(cc)
    if exe is None:
        raise CompilerNotFoundError(f"C compiler '{cc}' not found on PATH; install gcc to build FMUs")
    output.parent.mkdir(parents=True, exist_ok=True)
    # run from the sources' parent with relative paths: the compiler's messages then name
    # sources/… as inside the FMU, never the (temporary) build directory
    where = sources_dir.parent
    sources, target = os.path.relpath(sources_dir, where), os.path.relpath(output, where)
    cmd = [exe, *CFLAGS, f"-I{sources}", os.path.join(sources, wrapper), "-o", target, "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=where)
    if proc.returncode != 0:
        text = (proc.stderr or proc.stdout).replace(str(where) + os.sep, "").replace(str(where), ".")
        lines = text.strip().splitlines()
        head = "\n".join(lines[:15])
        raise FMUBuildError(f"{cc} failed (exit {proc.returncode}) compiling {output.name}:\n{head}")


CHECKSUM_SUFFIX = ".sha256"
#: bump when the cache layout or key changes (old entries are then simply not found)
CACHE_LAYOUT = "1"


def archive_sha256(path: str | os.PathLike) -> str:
    """sha256 of the whole file (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def checksum_path(fmu_path: str | os.PathLike) -> Path:
    """The checksum file recorded beside an FMU: ``<fmu>.sha256`` (``sha256sum -c`` format)."""
    fmu_path = Path(fmu_path)
    return fmu_path.with_name(fmu_path.name + CHECKSUM_SUFFIX)


def verify_fmu(fmu_path: str | os.PathLike) -> bool | None:
    """Does the whole archive match the checksum recorded beside it?  ``None`` when the FMU or
    its checksum file is missing (an incomplete or foreign entry), else True/False."""
    fmu_path = Path(fmu_path)
    try:
        recorded = checksum_path(fmu_path).read_text(encoding="utf-8").split()[0]
    except (OSError, IndexError, UnicodeDecodeError):
        return None
    try:
        return archive_sha256(fmu_path) == recorded
    except OSError:
        return None


@functools.lru_cache(maxsize=1)
def generator_sources_digest() -> str:
    """sha256 over the generator's own sources (``plant_models/fmugen/*.py`` and templates): a
    change of the generator changes every cache key even when it forgets a version bump."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted([*root.glob("*.py"), *(root / "templates").glob("*")]):
        if f.is_file():
            h.update(f"\0{f.relative_to(root).as_posix()}\0".encode())
            h.update(f.read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=8)
def compiler_identity(cc: str = "gcc") -> str:
    """What builds the binaries: the compiler's path, the first line of ``cc --version`` and
    its target (``cc -dumpmachine``); ``"none"`` when ``cc`` is not on PATH. A compiler
    upgrade thus changes every cache key: binaries are never reused across compilers."""
    exe = shutil.which(cc)
    if exe is None:
        return "none"
    lines = []
    for flag in ("--version", "-dumpmachine"):
        try:
            done = subprocess.run([exe, flag], capture_output=True, text=True, timeout=30)
            lines.append((done.stdout.strip().splitlines() or [""])[0])
        except (OSError, subprocess.SubprocessError):
            lines.append("")
    return " | ".join([exe, *lines])


def cache_key(defn: PlantDefinition, gen: GeneratedFMU | None = None, cc: str = "gcc") -> str:
    """The content key of ``defn``'s cached FMU (hex sha256): the generated model description
    and C sources (hence every resolved robot-file value and the plant definition's code), the
    generator version and compiler flags (all in the content hash), the generator's sources,
    the binary platform and the compiler (:func:`compiler_identity`)."""
    gen = gen or generate(defn)
    bindir, _ = platform_dir(gen.fmi_version)
    h = hashlib.sha256()
    for part in (f"fmugen-cache {CACHE_LAYOUT}", gen.content_hash, generator_sources_digest(), bindir,
                 compiler_identity(cc)):
        h.update(part.encode() + b"\0")
    return h.hexdigest()


def cache_path(defn: PlantDefinition, cache_dir: str | os.PathLike, gen: GeneratedFMU | None = None,
               cc: str = "gcc") -> Path:
    """``<cache_dir>/<name>-<key[:16]>/<name>.fmu``: the file keeps the model identifier as its
    name, the directory carries the content key, so different contents never share a file."""
    return Path(cache_dir) / f"{defn.name}-{cache_key(defn, gen, cc)[:16]}" / f"{defn.name}.fmu"


def _warn(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr, flush=True)


def _create_public(directory: Path, prefix: str, suffix: str) -> tuple[int, str]:
    """A new uniquely named file opened for writing with mode 0666 & ~umask (mkstemp would
    make it 0600: cache files are meant to be readable by other users)."""
    for _ in range(100):
        name = directory / f"{prefix}{os.getpid()}.{uuid.uuid4().hex[:12]}{suffix}"
        try:
            return os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), str(name)
        except FileExistsError:
            continue
    raise FileExistsError(f"cannot create a temporary file in {directory}")


def _write_atomically(path: Path, data: bytes) -> None:
    """Write ``data`` to a hidden temporary file beside ``path`` and rename it into place; an
    OSError names ``path`` (the cache file), never the temporary file."""
    try:
        fd, tmp = _create_public(path.parent, f".{path.name}.", ".tmp")
    except OSError as err:
        raise OSError(err.errno, err.strerror or str(err), str(path)) from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException as err:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(err, OSError):
            raise OSError(err.errno, err.strerror or str(err), str(path)) from None
        raise


def _clear_obstacles(fmu_path: Path) -> None:
    """Make room for a cache entry's files: an entry directory that is a file, or an FMU or
    checksum path that is a directory (a damaged or tampered cache), is removed with a
    one-line warning naming it, so that the entry is rebuilt instead of failing."""
    entry = fmu_path.parent
    if entry.is_symlink() or (entry.exists() and not entry.is_dir()):
        _warn(f"{entry} is not a directory (a damaged cache entry); rebuilding it")
        entry.unlink()
        return
    for path in (fmu_path, checksum_path(fmu_path)):
        if path.is_dir() and not path.is_symlink():
            _warn(f"{path} is a directory, not a cache file (a damaged cache entry); rebuilding it")
            shutil.rmtree(path)


def _archive_bytes(defn: PlantDefinition, gen: GeneratedFMU, cc: str) -> bytes:
    """Compile the generated sources (in a private temporary directory) and return the zipped
    FMU; deterministic for the same generated text and compiler."""
    bindir, suffix = platform_dir(gen.fmi_version)
    with tempfile.TemporaryDirectory(prefix=f"fmugen_{defn.name}_") as tmp:
        root = Path(tmp)
        src = root / "sources"
        src.mkdir()
        for name, text in gen.sources.items():
            (src / name).write_text(text, encoding="utf-8")
        lib_rel = f"binaries/{bindir}/{defn.name}{suffix}"
        compile_sources(src, root / lib_rel, cc, WRAPPER if gen.fmi_version == 2 else fmi3.WRAPPER3)
        files: dict[str, bytes] = {"modelDescription.xml": gen.model_description.encode("utf-8")}
        files[lib_rel] = (root / lib_rel).read_bytes()
        for name in sorted(gen.sources):
            files[f"sources/{name}"] = gen.sources[name].encode("utf-8")
        files[HASH_RESOURCE] = (gen.content_hash + "\n").encode()
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
            for arc, data in files.items():
                info = zipfile.ZipInfo(arc, date_time=(2020, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = (0o755 if arc == lib_rel else 0o644) << 16
                zf.writestr(info, data)
        return buffer.getvalue()


def _write_fmu(defn: PlantDefinition, gen: GeneratedFMU, fmu_path: Path, cc: str) -> Path:
    """Build into ``fmu_path`` and record its checksum beside it; both files appear by atomic
    rename (concurrent builders write identical bytes, readers never see a partial file)."""
    data = _archive_bytes(defn, gen, cc)
    _clear_obstacles(fmu_path)
    fmu_path.parent.mkdir(parents=True, exist_ok=True)
    _write_atomically(fmu_path, data)
    digest = hashlib.sha256(data).hexdigest()
    _write_atomically(checksum_path(fmu_path), f"{digest}  {fmu_path.name}\n".encode())
    return fmu_path


def _reusable(fmu_path: Path, gen: GeneratedFMU) -> bool:
    """An entry is used only when the whole archive matches its recorded checksum (and the
    content hash inside matches); a mismatch is reported on one line."""
    ok = verify_fmu(fmu_path)
    if ok is None:
        return False
    if not ok:
        _warn(f"{fmu_path} does not match its recorded checksum (corrupted or replaced); rebuilding it")
        return False
    if fmu_content_hash(fmu_path) != gen.content_hash:
        _warn(f"{fmu_path} holds a different model than its name says; rebuilding it")
        return False
    return True


_PRIVATE_DIRS: list[str] = []


def _private_dir() -> Path:
    """A temporary directory for read-only mode builds, removed when the process exits."""
    if not _PRIVATE_DIRS:
        _PRIVATE_DIRS.append(tempfile.mkdtemp(prefix="cdrm-cosim-fmus-"))
        atexit.register(shutil.rmtree, _PRIVATE_DIRS[0], True)
    return Path(_PRIVATE_DIRS[0])


#: whether :func:`cached_fmu` may write into its cache when the caller does not say
#: (``read_only_cache`` turns it off for a block of code: ``cdrm-cosim validate``)
_CACHE_WRITABLE: contextvars.ContextVar[bool] = contextvars.ContextVar("fmugen_cache_writable", default=True)


@contextlib.contextmanager
def read_only_cache():
    """Within the block, every :func:`cached_fmu` that is not told otherwise behaves as with
    ``write=False``: nothing is written into any cache (``cdrm-cosim validate`` runs in one)."""
    token = _CACHE_WRITABLE.set(False)
    try:
        yield
    finally:
        _CACHE_WRITABLE.reset(token)


def cached_fmu(defn: PlantDefinition, cache_dir: str | os.PathLike, *, write: bool | None = None, force: bool = False,
               cc: str = "gcc", fmi_version: int = 2) -> Path:
    """The FMU of ``defn`` from the content-keyed cache ``cache_dir`` (see :func:`cache_path`),
    built on first use.

    An entry is reused only if the whole archive matches the checksum recorded beside it
    (``<name>.fmu.sha256``); otherwise (corrupted, replaced) it is rebuilt with a one-line
    warning on stderr.  ``force`` rebuilds anyway.  With ``write=False`` nothing is written
    into ``cache_dir``: a valid entry is returned, a missing (or bad) one is built into a
    private temporary directory (removed at process exit) and that path returned.  Raises
    :class:`CompilerNotFoundError` / :class:`FMUBuildError` like :func:`build_fmu`.
    ``write=None`` (default): writable unless inside :func:`read_only_cache`.  ``fmi_version=3``:
    the FMI 3.0 form (its own key, so it never shares an entry with the FMI 2.0 one).
    """
    if write is None:
        write = _CACHE_WRITABLE.get()
    gen = generate(defn, fmi_version)
    path = cache_path(defn, cache_dir, gen, cc)
    if not force and _reusable(path, gen):
        if write:
            _mark_used(path)
        return path
    if not write:
        return _write_fmu(defn, gen, _private_dir() / path.parent.name / path.name, cc)
    with _entry_lock(path):
        if not force and verify_fmu(path) and fmu_content_hash(path) == gen.content_hash:
            return path  # built by another process while this one waited
        return _write_fmu(defn, gen, path, cc)


@contextlib.contextmanager
def _entry_lock(fmu_path: Path):
    """An exclusive lock on a cache entry while it is built (a file in ``<cache>/.locks/``), so
    that processes needing the same FMU at once (pytest-xdist or sweep workers) compile it once
    and the others reuse it; where no lock can be taken (no ``fcntl``, a read-only cache) they
    build side by side, their files appearing by atomic rename."""
    handle, lock = None, fmu_path.parent.parent / ".locks" / f"{fmu_path.parent.name}.lock"
    try:
        import fcntl

        lock.parent.mkdir(parents=True, exist_ok=True)
        handle = open(lock, "a")  # noqa: SIM115 (closed below)
        fcntl.flock(handle, fcntl.LOCK_EX)
    except (ImportError, OSError):
        if handle is not None:
            handle.close()
            handle = None
    try:
        yield
    finally:
        if handle is not None:  # the entry is complete (or failed): a waiting process rechecks it
            with contextlib.suppress(OSError):
                lock.unlink()
            handle.close()  # releases the lock


def _mark_used(fmu_path: Path) -> None:
    """The entry's last use: the modification time of its checksum file (what
    :func:`prune_cache` reads); a cache that cannot be written keeps its times."""
    try:
        os.utime(checksum_path(fmu_path))
    except OSError:
        pass


#: a cache entry's directory: ``<model>-<first 16 hex digits of its key>``
_ENTRY = re.compile(r"^(?P<model>.+)-[0-9a-f]{16}$")


def prune_cache(cache_dir: str | os.PathLike, unused_days: float) -> list[tuple[Path, int]]:
    """Remove the entries of the cache ``cache_dir`` (``<model>-<key16>/`` directories, see
    :func:`cache_path`) not used for ``unused_days`` days (0: every entry): built or reused
    by :func:`cached_fmu` before then, by the time of their checksum file (of the FMU when
    it has none). Anything else in ``cache_dir`` stays. Returns (directory, bytes) of each
    removed entry. A removed entry is simply built again when next needed; a process that
    has the FMU loaded keeps its copy."""
    cutoff = time.time() - unused_days * 86400.0
    removed = []
    root = Path(cache_dir)
    for entry in sorted(root.iterdir()) if root.is_dir() else ():
        match = _ENTRY.match(entry.name)
        if match is None or entry.is_symlink() or not entry.is_dir():
            continue
        fmu = entry / f"{match['model']}.fmu"
        marks = [p for p in (checksum_path(fmu), fmu) if p.is_file()]
        if not marks:  # not an entry of this cache (no FMU of its name)
            continue
        if unused_days > 0 and marks[0].stat().st_mtime >= cutoff:
            continue
        size = sum(f.stat().st_size for f in entry.rglob("*") if f.is_file())
        shutil.rmtree(entry)
        removed.append((entry, size))
    return removed


def build_fmu(defn: PlantDefinition, out_dir: str | os.PathLike, force: bool = False, cc: str = "gcc",
              fmi_version: int = 2) -> Path:
    """Build ``<out_dir>/<defn.name>.fmu`` (and its checksum ``<defn.name>.fmu.sha256``) and
    return its path.

    An existing FMU that matches its recorded checksum and whose stored content hash equals
    the freshly generated one is reused untouched (unless ``force``); one failing the checksum
    is rebuilt with a one-line warning.  The name does not carry the content: for a cache
    shared by several robot files use :func:`cached_fmu`.  Raises
    :class:`CompilerNotFoundError` without a compiler and :class:`FMUBuildError` when
    compilation fails.
    """
    fmu_path = Path(out_dir) / f"{defn.name}.fmu"
    gen = generate(defn, fmi_version)
    if not force and _reusable(fmu_path, gen):
        return fmu_path
    return _write_fmu(defn, gen, fmu_path, cc)
