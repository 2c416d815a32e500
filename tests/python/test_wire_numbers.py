"""Every wire number comes from protocol/pcw.dbc: generated for C, read from the DBC in Python.

1. build/gen/pcw_wire.h (protocol/gen_wire.py, run by the build) agrees with cantools' reading of
   the DBC for every message and signal: protocol version, periods, gaps, freshness, scales,
   offsets, raw ranges, enum maxima, page counts.
2. No hand-written copy of a wire number in the code that builds or reads frames. The scan below
   covers the C application, the port runner and the ports, the protocol C code, the frame
   builders of the C and target tests, pcwproto, pcwtool, the SIL/HIL/interface host side and the
   HIL harness. It flags
   - a C `#define` or a Python module/class constant whose name says it is a wire number (SCALE,
     RAW_MIN/MAX, PERIOD, GAP, CYCLE, HEARTBEAT, LSB, RES, PROTOCOL_VERSION, an enum's _MAX) and
     whose value is a number literal;
   - a float literal that equals a DBC signal scale used to scale a value (an operand of * or /,
     or a function argument: `raw * 0.005f`, `lrintf(x / 0.001f)`, `to_raw(v, 0.002f, ...)`).
   What it does not cover, by design: the plant's physics (host_sim/pcwsim/plant: encoder
   resolutions there are model defaults that the CAN glue drives_can.py overrides with the DBC's),
   the numpy reference and test tolerances. The checker is tested on planted copies first.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from cantools.database.can.c_source import camel_to_snake_case

import pcwproto
from pcwproto.codec import raw_limits
from pcwproto.dbc import min_interval_ms, send_type

ROOT = Path(__file__).resolve().parents[2]
WIRE_H = ROOT / "build" / "gen" / "pcw_wire.h"
DB = pcwproto.load_database()

C_SCOPE = ["firmware/app", "firmware/port", "firmware/ports", "protocol/c",
           "tests/c/app/app_test_util.c", "tests/target/test_app_m4.c"]
PY_SCOPE = ["protocol/pcwproto", "tools/pcwtool", "host_sim/pcwsim/sil.py",
            "host_sim/pcwsim/interface.py", "host_sim/pcwsim/hil.py",
            "host_sim/pcwsim/scenario.py", "host_sim/pcwsim/plant/drives_can.py",
            "tests/hil/fwharness.py"]

WIRE_NAME = re.compile(r"(SCALE|RAW_MIN|RAW_MAX|PERIOD|GAP|CYCLE|HEARTBEAT|LSB|_RES\b|RESOLUTION|"
                       r"PROTOCOL_VERSION|(CMD|SCHEME|STATUS|OP|FIELD|PAGE|STATE|RESULT)_MAX)",
                       re.IGNORECASE)
NUM = r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?[fFuUlL]*"
C_DEFINE = re.compile(rf"^\s*#\s*define\s+(\w+)\s+\(?\s*({NUM})\s*\)?\s*(?:/\*.*)?$")
PY_CONST = re.compile(rf"^(?:[A-Z_][A-Z0-9_]*|\s+[A-Z_][A-Z0-9_]*)\s*(?::\s*\w+)?\s*=\s*(.*)$")
GENERATED = {"pcw_wire.h", "pcw_can.h", "pcw_can.c"}


def _scales() -> set[float]:
    out = set()
    for msg in DB.messages:
        for sig in msg.signals:
            if sig.scale not in (1, 1.0) and not sig.is_float:
                out.add(float(sig.scale))
    # 0.5 (MoveProgress) is too common a factor to mean a copy (halves, averages).
    out.discard(0.5)
    return out


SCALES = _scales()


def _num(text: str) -> float | None:
    try:
        return float(re.sub(r"[fFuUlL]+$", "", text))
    except ValueError:
        return None


def _strip_c_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def _strip_py_comments(text: str) -> str:
    # docstrings and comments may mention numbers; only code counts
    text = re.sub(r'("""|\'\'\')(.*?)\1', lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    return re.sub(r"#[^\n]*", "", text)


# A scale scales: an operand of * or / (C and Python), or a C function argument (`, 0.002f`).
SCALE_USE_PY = re.compile(rf"(?:[*/]\s*({NUM}))|(?:(?<![\w.])({NUM})\s*[*/])")
SCALE_USE_C = re.compile(rf"(?:[*/,]\s*({NUM}))|(?:(?<![\w.])({NUM})\s*[*/])")


def scan_c(path: Path) -> list[str]:
    found = []
    text = _strip_c_comments(path.read_text())
    for n, line in enumerate(text.splitlines(), 1):
        m = C_DEFINE.match(line)
        if m and WIRE_NAME.search(m.group(1)):
            found.append(f"{path}:{n}: #define {m.group(1)} {m.group(2)} looks like a wire number")
            continue
        found += _scale_uses(SCALE_USE_C, path, n, line)
    return found


def _scale_uses(pattern: re.Pattern, path: Path, n: int, line: str) -> list[str]:
    found = []
    for lit in pattern.findall(line):
        for t in lit:
            v = _num(t) if t else None
            if v is not None and "." in t and any(math.isclose(v, s, rel_tol=1e-9) for s in SCALES):
                found.append(f"{path}:{n}: {t} is a DBC scale typed by hand: {line.strip()}")
    return found


def scan_py(path: Path) -> list[str]:
    found = []
    text = _strip_py_comments(path.read_text())
    for n, line in enumerate(text.splitlines(), 1):
        m = PY_CONST.match(line)
        if m:
            name = line.split("=")[0].split(":")[0].strip()
            value = m.group(1).strip()
            if WIRE_NAME.search(name) and (re.fullmatch(NUM, value) or
                                           re.fullmatch(r"\{[^}]*\}", value) and re.search(NUM, value)):
                found.append(f"{path}:{n}: {name} = {value} looks like a wire number")
                continue
        found += _scale_uses(SCALE_USE_PY, path, n, line)
    return found


def scan(paths: list[str]) -> list[str]:
    found = []
    for p in paths:
        base = ROOT / p
        files = [base] if base.is_file() else sorted(base.rglob("*"))
        for f in files:
            if f.name in GENERATED or not f.is_file():
                continue
            if f.suffix in (".c", ".h"):
                found += scan_c(f)
            elif f.suffix == ".py":
                found += scan_py(f)
    return found


# ---------------------------------------------------------------------------------------------

def _defines() -> dict[str, str]:
    if not WIRE_H.exists():
        pytest.fail(f"{WIRE_H.relative_to(ROOT)} is missing: run `make protocol` "
                    "(make test-python builds it)")
    out = {}
    for m in re.finditer(r"^#define (\w+) (.+)$", WIRE_H.read_text(), re.M):
        out[m.group(1)] = m.group(2).strip()
    return out


def _value(text: str) -> float:
    return float(re.sub(r"[fu]$", "", text.strip("()")))


def test_generated_header_agrees_with_the_dbc():
    d = _defines()
    assert _value(d["PCW_PROTOCOL_VERSION"]) == pcwproto.PROTOCOL_VERSION
    checked = 0
    for msg in DB.messages:
        m = camel_to_snake_case(msg.name).upper()
        spontaneous = send_type(msg) == "Spontaneous"
        assert _value(d[f"PCW_WIRE_{m}_PERIOD_US"]) == (0 if spontaneous else msg.cycle_time * 1000)
        assert _value(d[f"PCW_WIRE_{m}_MIN_GAP_US"]) == (min_interval_ms(msg) * 1000 if spontaneous else 0)
        for sig in msg.signals:
            s = f"PCW_WIRE_{m}_{camel_to_snake_case(sig.name).upper()}"
            if sig.choices:
                assert _value(d[f"{s}_MAX"]) == max(sig.choices) == sig.maximum
                checked += 1
                continue
            if sig.is_float or sig.name in ("Counter", "CRC"):
                continue
            lo, hi = raw_limits(msg.name, sig.name)
            assert _value(d[f"{s}_SCALE"]) == pytest.approx(sig.scale, rel=1e-12)
            assert _value(d[f"{s}_OFFSET"]) == pytest.approx(sig.offset, abs=1e-12)
            assert (_value(d[f"{s}_RAW_MIN"]), _value(d[f"{s}_RAW_MAX"])) == (lo, hi)
            assert _value(d[f"{s}_MAX"]) == pytest.approx(hi * sig.scale + sig.offset, rel=1e-9)
            checked += 1
    assert checked > 60


def test_the_scanner_finds_planted_copies(tmp_path):
    bad_c = tmp_path / "bad.c"
    bad_c.write_text("#define TORQUE_SCALE 0.005f\n#define CMD_MAX 5u\n"
                     "float f(int raw) { return (float)raw * 0.0001f; }\n"
                     "int g(float x) { return to_raw(x, 0.002f, 0, 9); }\n"
                     "/* 0.005f in a comment is fine */ float ok(float t) { return 0.5f * t; }\n")
    bad_py = tmp_path / "bad.py"
    bad_py.write_text("HEARTBEAT_PERIOD_S = 0.05\nclass H:\n    MIN_GAP_S = {'HostCommand': 0.05}\n"
                      "x = raw * 0.002\n# REQUEST_GAP_S = 0.02 in a comment is fine\n"
                      "PERIOD_S = pcwproto.control_period_s()\n")
    c, py = scan_c(bad_c), scan_py(bad_py)
    assert len(c) == 4, c
    assert len(py) == 3, py


def test_no_hand_written_copy_of_a_wire_number():
    found = scan(C_SCOPE + PY_SCOPE)
    assert not found, "wire numbers typed by hand (use build/gen/pcw_wire.h in C, pcwproto in " \
                      "Python):\n" + "\n".join(found)
