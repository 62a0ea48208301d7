"""Hostile library files and saves: every corrupt or crafted file ends in LibraryError, saves leave nothing behind.

Categories (one or more tests each): random bit flips anywhere in a saved file, and every
bit of its zip structure; deflate/CRC damage; unsupported, encrypted or lying zip headers;
deeply nested, non-JSON or non-UTF-8 metadata; a plain ``.npy``; members that are not
arrays or have another dtype, order or shape; huge declared shapes and compressed bombs;
FIFOs, directories and devices as paths; edits to anything the file holds (names, tasks,
values, world, version, dtypes) with the checksum left as it was; permission modes and
stale temporary files of saves.
"""

from __future__ import annotations

import io
import json
import os
import stat
import struct
import subprocess
import sys
import threading
import time
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from boolrl import LibraryError, SkillLibrary, Task, solve_evf
from boolrl.library_file import MAX_META_BYTES, MAX_VALUES_BYTES, TEMP_MARK, _digest, write_library


@pytest.fixture(scope="module")
def env(small):
    """The small lifelong world of tests/conftest.py, under the name these tests use."""
    return small


@pytest.fixture(scope="module")
def library(env):
    lib = SkillLibrary(env)
    for bits in ([1, 1, 0, 0, 1, 0], [0, 1, 0, 1, 0, 1], [1, 0, 1, 0, 0, 0]):
        lib.add(Task(bits), solve_evf(env, Task(bits)))
    return lib


@pytest.fixture(scope="module")
def saved(library, tmp_path_factory):
    """The bytes of a good library file."""
    return library.save(tmp_path_factory.mktemp("good") / "lib.npz").read_bytes()


def _same(a: SkillLibrary, b: SkillLibrary) -> bool:
    return (a.names == b.names and a.tasks == b.tasks
            and all(np.array_equal(a.evfs[n].values, b.evfs[n].values) for n in a.names))


def _load_outcome(data: bytes, path, env, library) -> str:
    """Write ``data`` and load it: "ok" if it loads as the original library, "error" for LibraryError."""
    path.write_bytes(data)
    try:
        loaded = SkillLibrary.load(path, env)
    except LibraryError:
        return "error"
    assert _same(loaded, library), "a damaged file loaded as a different library"
    return "ok"


def _members(data: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        return {i.filename: z.read(i) for i in z.infolist()}


def _zip(members: dict[str, bytes], compression: int = zipfile.ZIP_DEFLATED) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression) as z:
        for name, data in members.items():
            z.writestr(name, data)
    return buf.getvalue()


def _npy(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False)
    return buf.getvalue()


def _arrays(data: bytes) -> tuple[dict, np.ndarray, np.ndarray]:
    m = _members(data)
    meta = json.loads(np.load(io.BytesIO(m["meta.npy"])).tobytes())
    return meta, np.load(io.BytesIO(m["bits.npy"])), np.load(io.BytesIO(m["values.npy"]))


def _craft(meta: dict, bits: np.ndarray, values: np.ndarray, *, resign: bool = False, **override: bytes) -> bytes:
    """A library file with the given contents (checksum recomputed only if ``resign``)."""
    if resign:
        meta = dict(meta, sha256=_digest(meta, bits, values))
    members = {"meta.npy": _npy(np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)),
               "bits.npy": _npy(bits), "values.npy": _npy(values)}
    members.update(override)
    return _zip(members)


def _expect(data: bytes, path, env, match: str) -> None:
    path.write_bytes(data)
    with pytest.raises(LibraryError, match=match):
        SkillLibrary.load(path, env)


# --------------------------------------------------------------------------- bit flips
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_any_single_bit_flip_loads_the_same_library_or_raises_library_error(env, library, saved, tmp_path, data):
    bit = data.draw(st.integers(0, 8 * len(saved) - 1))
    flipped = bytearray(saved)
    flipped[bit // 8] ^= 1 << (bit % 8)
    assert _load_outcome(bytes(flipped), tmp_path / "flip.npz", env, library) in ("ok", "error")


def _structure_bytes(data: bytes) -> list[int]:
    """Offsets of the zip's structure: each local header (with its name) and the central directory to the end."""
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        infos = z.infolist()
    start_dir = data.index(b"PK\x01\x02")  # the first central-directory entry
    offsets = []
    for info in infos:
        offsets += range(info.header_offset, info.header_offset + 30 + len(info.filename.encode()))
    return offsets + list(range(start_dir, len(data)))


def test_every_bit_of_the_zip_structure_flipped(env, library, saved, tmp_path):
    outcomes = {"ok": 0, "error": 0}
    for offset in _structure_bytes(saved):
        for b in range(8):
            flipped = bytearray(saved)
            flipped[offset] ^= 1 << b
            outcomes[_load_outcome(bytes(flipped), tmp_path / "flip.npz", env, library)] += 1
    assert outcomes["error"] > 0 and sum(outcomes.values()) > 1000


def test_damaged_deflate_stream_and_crc(env, library, saved, tmp_path):
    with zipfile.ZipFile(io.BytesIO(saved)) as z:
        info = z.getinfo("values.npy")
    name_len, extra_len = struct.unpack_from("<HH", saved, info.header_offset + 26)  # the local header's own
    start = info.header_offset + 30 + name_len + extra_len
    for where in (start + 5, start + info.compress_size // 2, start + info.compress_size - 3):
        damaged = bytearray(saved)
        damaged[where] ^= 0xFF
        _expect(bytes(damaged), tmp_path / "z.npz", env, "corrupt")


# --------------------------------------------------------------------------- zip headers
def _patch_central(data: bytes, offset: int, fmt: str, value: int) -> bytes:
    """Set a field (at ``offset`` in every central-directory entry) to ``value``."""
    out, i = bytearray(data), data.find(b"PK\x01\x02")
    while i != -1:
        struct.pack_into(fmt, out, i + offset, value)
        i = data.find(b"PK\x01\x02", i + 4)
    return bytes(out)


def test_unsupported_compression_and_encryption_are_named(env, saved, tmp_path):
    _expect(_patch_central(saved, 10, "<H", 99), tmp_path / "m.npz", env, "unsupported compression")
    _expect(_patch_central(saved, 8, "<H", 0x1), tmp_path / "e.npz", env, "encrypted")


def test_truncations_and_junk(env, saved, tmp_path):
    for n in (0, 1, 4, 22, len(saved) // 3, len(saved) - 1):
        _expect(saved[:n], tmp_path / "t.npz", env, "truncated or corrupt")
    _expect(b"PK\x05\x06" + bytes(18), tmp_path / "empty.npz", env, "missing arrays")


# --------------------------------------------------------------------------- metadata
def test_deeply_nested_metadata(env, saved, tmp_path):
    meta, bits, values = _arrays(saved)
    nested = ("[" * 200_000 + "]" * 200_000).encode()
    data = _craft(meta, bits, values, **{"meta.npy": _npy(np.frombuffer(nested, dtype=np.uint8))})
    _expect(data, tmp_path / "deep.npz", env, "nested too deeply")


@pytest.mark.parametrize("raw, match", [(b"\xff\xfe{}", "not UTF-8"), (b"{not json", "not JSON"),
                                        (b"[1, 2]", "not a boolrl skill library"), (b'"x"', "not a boolrl")])
def test_metadata_that_is_not_a_library_header(env, saved, tmp_path, raw, match):
    meta, bits, values = _arrays(saved)
    data = _craft(meta, bits, values, **{"meta.npy": _npy(np.frombuffer(raw, dtype=np.uint8))})
    _expect(data, tmp_path / "meta.npz", env, match)


@pytest.mark.parametrize("edit, match", [
    (lambda m: m.update(version=1), "format version 1"),
    (lambda m: m.update(extra=1), "metadata fields"),
    (lambda m: m.update(dtypes={"bits": "|u1", "values": "<f4"}), "dtypes"),
    (lambda m: m.update(names="M0"), "list of strings"),
    (lambda m: m.update(shape=[3, 1, 1, 1]), "declares shape"),
    (lambda m: m["world"].update(gamma=0.9), "different world"),
])
def test_metadata_fields_are_checked(env, saved, tmp_path, edit, match):
    meta, bits, values = _arrays(saved)
    edit(meta)
    _expect(_craft(meta, bits, values, resign=True), tmp_path / "f.npz", env, match)


# --------------------------------------------------------------------------- the checksum covers everything
def _swap_names(meta: dict) -> dict:
    names = list(meta["names"])
    names[0], names[1] = names[1], names[0]
    return dict(meta, names=names)


@pytest.mark.parametrize("what", ["names", "names-reversed", "bits", "values", "shape-as-floats"])
def test_any_edit_with_the_old_checksum_is_detected(env, saved, tmp_path, what):
    meta, bits, values = _arrays(saved)
    bits, values = bits.copy(), values.copy()
    if what == "names":
        meta = _swap_names(meta)  # names on the wrong skills
    elif what == "bits":
        bits[0, 2] ^= 1
    elif what == "values":
        values[1, 3, 2, 1] = np.nextafter(values[1, 3, 2, 1], 2.0)
    elif what == "shape-as-floats":
        meta = dict(meta, shape=[float(x) for x in meta["shape"]])
    elif what == "names-reversed":
        meta = dict(meta, names=meta["names"][::-1])
    _expect(_craft(meta, bits, values), tmp_path / "edit.npz", env, "checksum")


def test_a_re_signed_file_with_bad_contents_is_still_refused(env, library, saved, tmp_path):
    meta, bits, values = _arrays(saved)
    _expect(_craft(meta, bits + 2, values, resign=True), tmp_path / "b.npz", env, "malformed task table")
    bad = values.copy()
    bad[0, 0, 0, 0] = np.nan
    _expect(_craft(meta, bits, bad, resign=True), tmp_path / "n.npz", env, "not finite")
    for names, match in ((["true", "M1", "M2"], "'true'"), (["M0", "lambda", "M2"], "lambda"),
                         (["a b", "M1", "M2"], "'a b'"), (["M0", "M0", "M2"], "already")):
        _expect(_craft(dict(meta, names=names), bits, values, resign=True), tmp_path / "x.npz", env, match)


# --------------------------------------------------------------------------- members
def test_a_plain_npy_and_other_zip_contents(env, saved, tmp_path):
    plain = tmp_path / "plain.npy"
    np.save(plain, np.zeros(3))
    with pytest.raises(LibraryError, match="plain .npy"):
        SkillLibrary.load(plain, env)
    m = _members(saved)
    _expect(_zip({k: v for k, v in m.items() if k != "bits.npy"}), tmp_path / "miss.npz", env, "missing arrays: bits")
    _expect(_zip({**m, "evil.npy": b"x"}), tmp_path / "extra.npz", env, "unexpected members: evil.npy")
    _expect(_zip({**m, "bits.npy": b"hello, not an array"}), tmp_path / "na.npz", env, "corrupt")
    _expect(_zip({**m, "bits.npy": m["bits.npy"][:-4]}), tmp_path / "short.npz", env, "fewer bytes")
    _expect(_zip({**m, "bits.npy": m["bits.npy"] + b"\0" * 8}), tmp_path / "long.npz", env, "more bytes")


def test_members_of_another_dtype_order_or_shape_are_refused_not_converted(env, saved, tmp_path):
    meta, bits, values = _arrays(saved)
    cases = [
        ({"values.npy": _npy(values.astype("<f4"))}, "dtype <f4, expected <f8"),
        ({"values.npy": _npy(values.astype(">f8"))}, "dtype >f8, expected <f8"),
        ({"bits.npy": _npy(bits.astype(bool))}, "dtype |b1, expected |u1"),
        ({"bits.npy": _npy(np.asfortranarray(np.ascontiguousarray(bits.T).T))}, "Fortran order"),
        ({"values.npy": _npy(values[:2])}, "this world needs"),
        ({"meta.npy": _npy(np.zeros((2, 2), dtype=np.uint8))}, "shape"),
    ]
    for override, match in cases:
        _expect(_craft(meta, bits, values, resign=True, **override), tmp_path / "d.npz", env, match)
    obj = tmp_path / "obj.npz"
    np.savez(obj, values=np.array([{"evil": 1}], dtype=object), bits=bits, meta=np.zeros(1, np.uint8))
    with pytest.raises(LibraryError, match="dtype"):
        SkillLibrary.load(obj, env)


def _npy_header(shape: tuple[int, ...], dtype: str) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": dtype, "fortran_order": False, "shape": shape})
    return buf.getvalue()


def test_huge_declared_shapes_are_refused_from_the_headers(env, saved, tmp_path, monkeypatch):
    meta, bits, values = _arrays(saved)
    S, G, A = values.shape[1:]
    # A tiny file whose values header declares a table of a terabyte: refused before reading.
    data = _craft(meta, bits, values, **{"values.npy": _npy_header((3, 10**9, G, A), "<f8")})
    assert len(data) < 4000
    _expect(data, tmp_path / "huge.npz", env, "this world needs")
    # Metadata naming more skills than the limit allows: refused before any array is read.
    # (A limit of two skills' values here, so that the file stays small.)
    monkeypatch.setattr("boolrl.library_file.MAX_VALUES_BYTES", 2 * S * G * A * 8)
    _expect(saved, tmp_path / "many.npz", env, "declares 3 skills .* over the limit")
    monkeypatch.undo()
    assert MAX_VALUES_BYTES == 1 << 30
    # A metadata member declaring more than MAX_META_BYTES.
    big_meta = _npy_header((MAX_META_BYTES + 1,), "|u1")
    _expect(_craft(meta, bits, values, **{"meta.npy": big_meta}), tmp_path / "bm.npz", env, "declares|shape")


def test_compressed_bombs_cost_no_more_than_their_declared_size(env, saved, tmp_path):
    meta, bits, values = _arrays(saved)
    header = _npy_header(values.shape, "<f8")
    bomb = header + bytes(64 * 2**20)  # 64 MiB of zeros, a few tens of KB compressed
    data = _craft(meta, bits, values, **{"values.npy": bomb})
    assert len(data) < 2**20
    _expect(data, tmp_path / "bomb.npz", env, "declares .* bytes")
    # The same bomb with its declared sizes lowered to what the array needs: zipfile stops
    # inflating at the declared size, and the CRC no longer matches.
    honest = header + bytes(values.nbytes)
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        info = z.getinfo("values.npy")
    lied = bytearray(data)
    struct.pack_into("<I", lied, info.header_offset + 22, len(honest))  # local header: uncompressed size
    i = data.find(b"PK\x01\x02")
    while i != -1:
        if data[i + 46: i + 46 + len(b"values.npy")] == b"values.npy":
            struct.pack_into("<I", lied, i + 24, len(honest))  # central directory: uncompressed size
        i = data.find(b"PK\x01\x02", i + 4)
    _expect(bytes(lied), tmp_path / "lied.npz", env, "corrupt|checksum")


# --------------------------------------------------------------------------- paths
def _finishes(fn, seconds: float = 30.0):
    """Run ``fn`` in a thread; return its exception (or None), failing if it blocks."""
    box: list = []

    def run():
        try:
            fn()
            box.append(None)
        except BaseException as exc:  # noqa: BLE001 — handed back to the test
            box.append(exc)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(seconds)
    assert not t.is_alive(), "the call blocked"
    return box[0]


def test_fifos_directories_and_devices_are_refused_without_blocking(env, tmp_path):
    fifo = tmp_path / "lib.fifo"
    os.mkfifo(fifo)
    link = tmp_path / "link.npz"
    link.symlink_to(fifo)
    for path in (fifo, link, tmp_path, "/dev/zero", "/dev/null"):
        if not os.path.exists(path):
            continue
        exc = _finishes(lambda: SkillLibrary.load(path, env))
        assert isinstance(exc, LibraryError) and "not a regular file" in str(exc)
    exc = _finishes(lambda: SkillLibrary.load(tmp_path / "missing.npz", env))
    assert isinstance(exc, LibraryError) and "no library file" in str(exc)


@pytest.mark.parametrize("bad", [3, None, b"lib.npz", "lib\0.npz", ["lib.npz"]])
def test_paths_that_are_not_paths(env, library, bad):
    with pytest.raises(LibraryError, match="needs a file path"):
        SkillLibrary.load(bad, env)
    with pytest.raises(LibraryError, match="needs a file path"):
        library.save(bad)


def test_saving_over_a_directory_or_under_a_file_is_refused(library, tmp_path):
    (tmp_path / "adir").mkdir()
    with pytest.raises(LibraryError, match="not a regular file"):
        library.save(tmp_path / "adir")
    (tmp_path / "afile").write_text("x")
    with pytest.raises(LibraryError, match="cannot write"):
        library.save(tmp_path / "afile" / "lib.npz")


# --------------------------------------------------------------------------- saves
@pytest.mark.parametrize("mode", [0o644, 0o640, 0o600, 0o664])
def test_saving_keeps_the_existing_files_mode(library, tmp_path, mode):
    path = tmp_path / "lib.npz"
    path.write_bytes(b"old")
    os.chmod(path, mode)
    library.save(path)
    assert stat.S_IMODE(os.stat(path).st_mode) == mode


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_a_new_file_gets_the_umask_default(library, tmp_path, umask):
    old = os.umask(umask)
    try:
        path = library.save(tmp_path / f"new{umask}.npz")
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o666 & ~umask


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_a_later_save_removes_temporary_files_of_dead_or_old_saves(env, library, tmp_path):
    path = tmp_path / "lib.npz"
    dead = tmp_path / f"lib.npz{TEMP_MARK}{_dead_pid()}-0a1b2c.tmp"
    mine = tmp_path / f"lib.npz{TEMP_MARK}{os.getpid()}-3d4e5f.tmp"  # as if another save of ours is running
    old = tmp_path / f"lib.npz{TEMP_MARK}{os.getpid()}-6a7b8c.tmp"
    other = tmp_path / f"other.npz{TEMP_MARK}{_dead_pid()}-9d0e1f.tmp"  # another library's: not ours to judge
    for p in (dead, mine, old, other):
        p.write_bytes(b"x" * 1000)
    two_days = time.time() - 2 * 24 * 3600
    os.utime(old, (two_days, two_days))
    library.save(path)
    assert not dead.exists() and not old.exists()
    assert mine.exists() and other.exists()
    assert _same(SkillLibrary.load(path, env), library)


def test_a_save_killed_mid_write_is_cleaned_by_the_next_save(env, library, tmp_path):
    """A real process killed while writing: its temporary file is left, the next save removes it."""
    path = tmp_path / "lib.npz"
    library.save(path)
    before = path.read_bytes()
    script = (
        "import os, time\n"
        "import boolrl.library_file as lf\n"
        "from boolrl import FourRooms, SkillLibrary\n"
        f"env = FourRooms(layout={env.layout!r}, goals={list(env.goals)!r}, max_steps={env.max_steps})\n"
        f"lib = SkillLibrary.load({str(path)!r}, env)\n"
        "real_open = os.fdopen\n"
        "# the file object of the save writes 100 bytes, then hangs, as a slow disk would\n"
        "class Stuck:\n"
        "    def __init__(self, f): self.f = f\n"
        "    def __enter__(self): return self\n"
        "    def __exit__(self, *a): self.f.close()\n"
        "    def fileno(self): return self.f.fileno()\n"
        "    def write(self, b): self.f.write(b[:100]); self.f.flush(); print('writing', flush=True); time.sleep(60)\n"
        "lf.os.fdopen = lambda fd, mode: Stuck(real_open(fd, mode))\n"
        f"lib.save({str(path)!r})\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert proc.stdout.readline().strip() == "writing"
    proc.kill()
    proc.wait()
    left = list(tmp_path.glob(f"lib.npz{TEMP_MARK}*.tmp"))
    assert len(left) == 1 and path.read_bytes() == before  # the old library is intact
    library.save(path)
    assert not list(tmp_path.glob(f"lib.npz{TEMP_MARK}*.tmp"))
    assert _same(SkillLibrary.load(path, env), library)
