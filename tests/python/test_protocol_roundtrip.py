"""Round trips between the C code generated from protocol/pcw.dbc and cantools' Python decoding.

The C side is build/host/libpcw_can.so (`make protocol`: build/gen/pcw_can.c + protocol/c/pcw_e2e.c)
loaded with ctypes; its structs are mirrored from the generated header itself, so a change in the
generator's layout shows up here rather than as silent corruption. For every message: C pack ->
cantools decode and cantools encode -> C unpack, at every signal's range limits and for random raw
values (hypothesis), plus the single-precision scaling helpers against cantools' physical values.
The E2E CRC and the counter receiver are checked C against Python.
"""
from __future__ import annotations

import ctypes
import functools
import math
import random
import re
import struct
from pathlib import Path

import pytest
from cantools.database.can.c_source import camel_to_snake_case
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pcwproto
from pcwproto import e2e
from pcwproto.codec import raw_limits

ROOT = Path(__file__).resolve().parents[2]
LIB_PATH = ROOT / "build" / "host" / "libpcw_can.so"
GEN_H = ROOT / "build" / "gen" / "pcw_can.h"
DB = pcwproto.load_database()
MESSAGES = sorted(DB.messages, key=lambda m: m.frame_id)

CTYPES = {
    "uint8_t": ctypes.c_uint8, "int8_t": ctypes.c_int8, "uint16_t": ctypes.c_uint16,
    "int16_t": ctypes.c_int16, "uint32_t": ctypes.c_uint32, "int32_t": ctypes.c_int32,
    "uint64_t": ctypes.c_uint64, "int64_t": ctypes.c_int64, "float": ctypes.c_float,
}


def _require_build() -> None:
    if not LIB_PATH.exists() or not GEN_H.exists():
        pytest.fail(f"{LIB_PATH.relative_to(ROOT)} is missing: run `make protocol` (make test-python "
                    "builds it)")


@pytest.fixture(scope="module")
def lib() -> ctypes.CDLL:
    _require_build()
    return ctypes.CDLL(str(LIB_PATH))


def _structs() -> dict[str, type[ctypes.Structure]]:
    """ctypes mirrors of the generated message structs, parsed from build/gen/pcw_can.h."""
    _require_build()
    text = GEN_H.read_text()
    out: dict[str, type[ctypes.Structure]] = {}
    for name, body in re.findall(r"struct (pcw_can_\w+_t) \{(.*?)\};", text, re.S):
        body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
        fields = [(fname, CTYPES[ftype]) for ftype, fname in re.findall(r"(\w+) (\w+);", body)]
        out[name] = type(name, (ctypes.Structure,), {"_fields_": fields})
    return out


@pytest.fixture(scope="module")
def structs() -> dict[str, type[ctypes.Structure]]:
    return _structs()


def c_name(msg) -> str:
    return f"pcw_can_{camel_to_snake_case(msg.name)}"


def page_signals(msg, page: int | None) -> list:
    """The signals present in a frame of msg (for a multiplexed message: those of one page)."""
    out = []
    for node in msg.signal_tree:
        if isinstance(node, str):
            out.append(msg.get_signal_by_name(node))
        else:
            for mux, pages in node.items():
                out.append(msg.get_signal_by_name(mux))
                out.extend(msg.get_signal_by_name(s) for s in pages[page] if isinstance(s, str))
    return out


def pages_of(msg) -> list[int | None]:
    for node in msg.signal_tree:
        if isinstance(node, dict):
            return sorted(next(iter(node.values())).keys())
    return [None]


def mux_name(msg) -> str | None:
    for node in msg.signal_tree:
        if isinstance(node, dict):
            return next(iter(node))
    return None


def c_pack(lib, structs, msg, raw: dict) -> bytes:
    s = structs[c_name(msg) + "_t"]()
    for sig_name, value in raw.items():
        setattr(s, camel_to_snake_case(sig_name), value)
    buf = (ctypes.c_uint8 * msg.length)()
    pack = getattr(lib, c_name(msg) + "_pack")
    pack.restype = ctypes.c_int
    n = pack(buf, ctypes.byref(s), ctypes.c_size_t(msg.length))
    assert n == msg.length, f"{msg.name}: pack returned {n}"
    return bytes(buf)


def c_unpack(lib, structs, msg, data: bytes) -> ctypes.Structure:
    s = structs[c_name(msg) + "_t"]()
    unpack = getattr(lib, c_name(msg) + "_unpack")
    unpack.restype = ctypes.c_int
    buf = (ctypes.c_uint8 * len(data)).from_buffer_copy(data)
    assert unpack(ctypes.byref(s), buf, ctypes.c_size_t(len(data))) == 0
    return s


def same_raw(sig, a, b) -> bool:
    if sig.is_float:  # compare as single precision bit patterns
        return struct.pack("<f", a) == struct.pack("<f", b)
    return int(a) == int(b)


def roundtrip(lib, structs, msg, raw: dict) -> None:
    """C pack == cantools encode; cantools decodes the C bytes; C unpacks cantools' bytes."""
    page = raw.get(mux_name(msg)) if mux_name(msg) else None
    sigs = page_signals(msg, page)
    data_c = c_pack(lib, structs, msg, raw)
    data_py = msg.encode({s.name: raw[s.name] for s in sigs}, scaling=False, strict=True)
    assert data_c == data_py, f"{msg.name} {raw}: C {data_c.hex()} != cantools {data_py.hex()}"
    decoded = msg.decode(data_c, decode_choices=False, scaling=False)
    for sig in sigs:
        assert same_raw(sig, decoded[sig.name], raw[sig.name]), (msg.name, sig.name)
    back = c_unpack(lib, structs, msg, data_py)
    for sig in sigs:
        assert same_raw(sig, getattr(back, camel_to_snake_case(sig.name)), raw[sig.name]), (
            msg.name, sig.name)


def raw_range(msg, sig) -> tuple:
    lo, hi = raw_limits(msg.name, sig.name)
    if sig.is_float:
        return lo, hi
    return int(lo), int(hi)


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: m.name)
def test_roundtrip_range_limits(lib, structs, msg):
    for page in pages_of(msg):
        sigs = page_signals(msg, page)
        for pick in (0, 1, "zero"):
            raw = {}
            for sig in sigs:
                lo, hi = raw_range(msg, sig)
                raw[sig.name] = (lo, hi)[pick] if pick != "zero" else max(lo, min(hi, 0))
                if sig.is_float:
                    raw[sig.name] = struct.unpack("<f", struct.pack("<f", raw[sig.name]))[0]
            if page is not None:
                raw[mux_name(msg)] = page
            roundtrip(lib, structs, msg, raw)


def raw_values(msg):
    """Strategy: a raw value for every signal of one page of msg."""

    @st.composite
    def build(draw):
        page = draw(st.sampled_from(pages_of(msg)))
        raw = {}
        for sig in page_signals(msg, page):
            lo, hi = raw_range(msg, sig)
            if sig.is_float:
                lo, hi = (struct.unpack("<f", struct.pack("<f", v))[0] for v in (lo, hi))
                raw[sig.name] = draw(st.floats(min_value=lo, max_value=hi, width=32,
                                               allow_nan=False, allow_infinity=False))
            else:
                raw[sig.name] = draw(st.integers(min_value=lo, max_value=hi))
        if page is not None:
            raw[mux_name(msg)] = page
        return raw

    return build()


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: m.name)
def test_roundtrip_random(lib, structs, msg):
    @settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow],
              database=None)
    @given(raw_values(msg))
    def check(raw):
        roundtrip(lib, structs, msg, raw)

    check()


@functools.lru_cache(maxsize=1)
def _gen_header() -> str:
    return GEN_H.read_text()


def _c_scaling(lib, msg, sig):
    base = f"{c_name(msg)}_{camel_to_snake_case(sig.name)}"
    ctype = CTYPES[re.search(rf"(\w+) {base}_encode\(", _gen_header()).group(1)]
    enc = getattr(lib, base + "_encode")
    enc.restype, enc.argtypes = ctype, [ctypes.c_float]
    dec = getattr(lib, base + "_decode")
    dec.restype, dec.argtypes = ctypes.c_float, [ctype]
    rng = getattr(lib, base + "_is_in_range")
    rng.restype, rng.argtypes = ctypes.c_bool, [ctype]
    return enc, dec, rng


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: m.name)
def test_c_scaling_matches_cantools(lib, msg):
    """The generated single-precision _encode/_decode agree with cantools' physical values on
    every raw value at and near the limits, and _is_in_range accepts exactly the DBC range."""
    rnd = random.Random(msg.frame_id)
    for sig in msg.signals:
        if sig.is_float:
            continue
        enc, dec, in_range = _c_scaling(lib, msg, sig)
        lo, hi = raw_range(msg, sig)
        samples = {lo, hi, lo + 1, hi - 1, max(lo, min(hi, 0))} | {rnd.randint(lo, hi) for _ in range(20)}
        for raw in sorted(samples):
            phys = sig.scale * raw + sig.offset
            assert math.isclose(dec(raw), phys, rel_tol=1e-6, abs_tol=1e-6), (sig.name, raw)
            if abs(raw) <= 1 << 24:  # float has 24 mantissa bits: SimTime is used raw only
                assert enc(phys) == raw, (msg.name, sig.name, raw, phys)
            assert in_range(raw)
        bits_hi = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
        if hi < bits_hi:  # a representable raw value past the DBC maximum must be refused
            assert not in_range(hi + 1), (msg.name, sig.name)


@pytest.fixture(scope="module")
def e2e_c(lib):
    lib.pcw_e2e_crc8.restype = ctypes.c_uint8
    lib.pcw_e2e_crc8.argtypes = [ctypes.c_char_p, ctypes.c_size_t]
    lib.pcw_e2e_frame_crc.restype = ctypes.c_int
    lib.pcw_e2e_frame_crc.argtypes = [ctypes.c_uint32, ctypes.c_char_p, ctypes.c_uint8,
                                      ctypes.POINTER(ctypes.c_uint8)]
    lib.pcw_e2e_protect.restype = ctypes.c_int
    lib.pcw_e2e_protect.argtypes = [ctypes.c_uint32, ctypes.c_void_p, ctypes.c_uint8, ctypes.c_uint8]
    return lib


def test_crc8_check_value_c_and_python(e2e_c):
    assert pcwproto.crc8_j1850(b"123456789") == 0x4B
    assert e2e_c.pcw_e2e_crc8(b"123456789", 9) == 0x4B
    # AUTOSAR CRC library SAE J1850 examples
    for data, crc in [(bytes(4), 0x59), (b"\xf2\x01\x83", 0x37), (b"\x0f\xaa\x00\x55", 0x79),
                      (b"\x00\xff\x55\x11", 0xB8), (b"\x33\x22\x55\xaa\xbb\xcc\xdd\xee\xff", 0xCB),
                      (b"\x92\x6b\x55", 0x8C), (b"\xff" * 4, 0x74), (b"", 0x00)]:
        assert pcwproto.crc8_j1850(data) == crc
        assert e2e_c.pcw_e2e_crc8(data, len(data)) == crc


def test_readme_worked_example():
    """protocol/README.md: HostHeartbeat (0x080), Counter 3 -> 30 7B; HostCommand ENABLE."""
    assert pcwproto.encode("HostHeartbeat", {}, counter=3).data == bytes.fromhex("307b")
    msg = pcwproto.encode("HostCommand", {"Command": "ENABLE", "Scheme": "MIFDC",
                                          "Compensation": 1, "TorqueLimits": 1}, counter=3)
    assert bytes(msg.data) == bytes.fromhex("d130ed")
    assert pcwproto.crc8_j1850(bytes([0x10, 0x00, 0xD1, 0x30])) == 0xED


@settings(max_examples=300, deadline=None, database=None)
@given(frame_id=st.integers(0, 0x7FF), data=st.binary(min_size=2, max_size=8),
       counter=st.integers(0, 15))
def test_frame_crc_and_protect_c_equals_python(lib, frame_id, data, counter):
    lib.pcw_e2e_frame_crc.restype = ctypes.c_int
    lib.pcw_e2e_protect.restype = ctypes.c_int
    crc = ctypes.c_uint8()
    assert lib.pcw_e2e_frame_crc(ctypes.c_uint32(frame_id), data, ctypes.c_uint8(len(data)),
                                 ctypes.byref(crc)) == 0
    assert crc.value == pcwproto.frame_crc(frame_id, data)
    buf = ctypes.create_string_buffer(data, len(data))
    assert lib.pcw_e2e_protect(ctypes.c_uint32(frame_id), buf, ctypes.c_uint8(len(data)),
                               ctypes.c_uint8(counter)) == 0
    protected = pcwproto.protect(frame_id, data, counter)
    assert buf.raw == protected
    assert pcwproto.verify(frame_id, protected)
    assert pcwproto.frame_counter(protected) == counter


class CRx(ctypes.Structure):
    _fields_ = [("max_delta", ctypes.c_uint8), ("sync_count", ctypes.c_uint8),
                ("last", ctypes.c_uint8), ("sync_left", ctypes.c_uint8), ("have_last", ctypes.c_bool)]


@settings(max_examples=200, deadline=None, database=None)
@given(max_delta=st.integers(1, 15), sync_count=st.integers(0, 15),
       counters=st.lists(st.integers(0, 15), min_size=1, max_size=60))
def test_counter_receiver_c_equals_python(lib, max_delta, sync_count, counters):
    lib.pcw_e2e_rx_init.restype = ctypes.c_int
    lib.pcw_e2e_rx_counter.restype = ctypes.c_int
    rx_c = CRx()
    assert lib.pcw_e2e_rx_init(ctypes.byref(rx_c), ctypes.c_uint8(max_delta),
                               ctypes.c_uint8(sync_count)) == 0
    rx_py = pcwproto.CounterReceiver(max_delta, sync_count)
    for c in counters:
        res = ctypes.c_int(-1)
        assert lib.pcw_e2e_rx_counter(ctypes.byref(rx_c), ctypes.c_uint8(c), ctypes.byref(res)) == 0
        assert res.value == rx_py.check_counter(c)


def test_counter_receiver_rules():
    rx = pcwproto.CounterReceiver(max_delta=3)
    assert rx.check_counter(14) is e2e.Check.INITIAL
    assert rx.check_counter(15) is e2e.Check.OK
    assert rx.check_counter(15) is e2e.Check.REPEATED          # repeat rejected
    assert not e2e.Check.REPEATED.accepted
    assert rx.check_counter(1) is e2e.Check.JUMP               # 15 -> 1: one lost, wraps
    assert rx.check_counter(4) is e2e.Check.JUMP               # two lost: the tolerance
    assert e2e.Check.JUMP.accepted
    assert rx.check_counter(9) is e2e.Check.WRONG_SEQUENCE     # four lost: rejected ...
    assert rx.check_counter(10) is e2e.Check.OK                # ... and resynchronised
    rx.reset()
    assert rx.check_counter(10) is e2e.Check.INITIAL
    with pytest.raises(ValueError):
        pcwproto.CounterReceiver(max_delta=0)
