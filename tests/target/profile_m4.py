#!/usr/bin/env python3
"""Where the instructions of the control step go, and what they cost in cycles: a flat profile
and an instruction-mix cycle estimate from QEMU's own trace.

Runs the benchmark image under qemu-system-arm with -d in_asm,exec,nochain: in_asm gives the guest
instructions of every translated block, exec (with chaining off) logs every block executed. Each
execution is attributed to the function that contains the block. The SysTick calibration loop
(`spin`) is left out; the benchmark's set-up (a few thousand instructions) is included.

Cycle estimate (QEMU itself is not cycle accurate). Core cycles per instruction from the
Cortex-M4 TRM (ARM DDI 0439B, ch. 3.3) and its FPU chapter (ch. 7.2): data processing 1,
LDR/STR 2, LDM/STM/PUSH/POP/VLDM/VSTM/VPUSH/VPOP 1+N, SDIV/UDIV 7 (2..12), MUL/MLA 1/2,
branch taken 1+P with P = 2 (refill 1..3), not taken 1, TBB/TBH 2+P, VADD/VSUB/VMUL/VNEG/VABS/
VCMP/VCVT/VMOV 1, VMLA/VMLS/VFMA/VFMS/VNMLA/VNMLS 3, VDIV/VSQRT 14, VLDR/VSTR 2. Taken or not
is known from the trace (the next block does or does not start right after the branch).
 - "low": those core cycles with zero-wait-state memory.
 - "high": plus flash at 5 wait states with the ART accelerator assumed to miss on every taken
   branch (6 cycles to fetch the target's 128-bit line), and sequential code limited to one
   128-bit line per 6 cycles (prefetch). The truth on the board lies in between.

usage: profile_m4.py [--json OUT.json] QEMU_CMD... -- ELF [TOP]
"""
import collections
import json
import os
import re
import subprocess
import sys
import tempfile

P_REFILL = 2
FLASH_LINE_CYCLES = 6  # 5 wait states + 1
FLASH_LINE_BYTES = 16

INS_RE = re.compile(r"^0x([0-9a-f]+):\s+([0-9a-f]{4})( [0-9a-f]{4})?\s+(\S+)\s*(.*)$")
EXEC_RE = re.compile(r"^Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/[0-9a-f]+/[0-9a-f]+\] (\S*)")


def nregs(ops):
    m = re.search(r"\{([^}]*)\}", ops)
    if not m:
        return 1
    n = 0
    for part in m.group(1).split(","):
        part = part.strip()
        words = 2 if part.startswith("d") else 1
        if "-" in part:
            a, b = (x.strip() for x in part.split("-"))
            n += (int(b[1:]) - int(a[1:]) + 1) * words
        elif part:
            n += words
    return n


def is_branch(mn, ops):
    base = mn.split(".")[0]
    if base in ("b", "bl", "bx", "blx", "cbz", "cbnz", "tbb", "tbh"):
        return True
    if re.fullmatch(r"b(eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le)", base):
        return True
    if base in ("pop", "ldm", "ldmia") and "pc" in ops:
        return True
    return base == "mov" and ops.startswith("pc")


def core_cycles(mn, ops):
    """Cycles of one instruction, branch refill excluded (added per taken branch)."""
    base = mn.split(".")[0]
    if base in ("vdiv", "vsqrt"):
        return 14
    if base in ("vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"):
        return 3
    if base in ("vldr", "vstr"):
        return 2
    if base in ("vldm", "vstm", "vldmia", "vstmia", "vldmdb", "vstmdb", "vpush", "vpop",
                "ldm", "ldmia", "ldmdb", "stm", "stmia", "stmdb", "push", "pop"):
        return 1 + nregs(ops)
    if base.startswith("ldr") or base.startswith("str"):
        return 3 if base in ("ldrd", "strd") else 2
    if base in ("sdiv", "udiv"):
        return 7
    if base in ("mla", "mls", "umull", "smull", "umlal", "smlal"):
        return 2 if base in ("mla", "mls") else 1
    if base in ("tbb", "tbh"):
        return 2
    if base in ("dsb", "isb", "dmb"):
        return 4
    return 1


def main(argv):
    args = argv[1:]
    json_out = None
    if args[:1] == ["--json"]:
        json_out, args = args[1], args[2:]
    if "--" not in args:
        sys.stderr.write(__doc__)
        return 2
    i = args.index("--")
    qemu, rest = args[:i], args[i + 1:]
    elf = rest[0]
    top = int(rest[1]) if len(rest) > 1 else 25
    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "trace.log")
        r = subprocess.run(qemu + ["-d", "in_asm,exec,nochain", "-D", log, "-kernel", elf],
                           capture_output=True, text=True, timeout=300, check=False)
        if r.returncode != 0:
            print(r.stdout + r.stderr)
            return 1
        blocks = {}  # start pc -> (n, core cycles, end address, last is branch, bytes)
        per_fn = collections.Counter()
        mix = collections.Counter()
        cur = None
        prev_end, prev_branch, prev_fn_spin = None, False, False
        cyc_low = 0
        taken = 0
        fetched_bytes = 0
        total = 0

        def close(b):
            if b is not None:
                blocks[b["pc"]] = b

        with open(log, encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.startswith("IN:"):
                    close(cur)
                    cur = None
                    continue
                m = INS_RE.match(line)
                if m:
                    pc = int(m.group(1), 16)
                    size = 4 if m.group(3) else 2
                    mn, ops = m.group(4), m.group(5)
                    if cur is None:
                        cur = {"pc": pc, "n": 0, "cyc": 0, "mix": collections.Counter(),
                               "end": pc, "branch": False}
                    cur["n"] += 1
                    cur["cyc"] += core_cycles(mn, ops)
                    cur["mix"][mn.split(".")[0]] += 1
                    cur["end"] = pc + size
                    cur["branch"] = is_branch(mn, ops)
                    continue
                m = EXEC_RE.match(line)
                if m:
                    close(cur)
                    cur = None
                    pc = int(m.group(1), 16)
                    fn = m.group(2) or hex(pc)
                    b = blocks.get(pc)
                    if b is None:
                        continue
                    spin = fn.startswith("spin")
                    if prev_branch and prev_end is not None and pc != prev_end and not prev_fn_spin:
                        taken += 1
                    prev_end, prev_branch, prev_fn_spin = b["end"], b["branch"], spin
                    if spin:
                        continue
                    per_fn[fn] += b["n"]
                    total += b["n"]
                    cyc_low += b["cyc"]
                    fetched_bytes += b["end"] - b["pc"]
                    mix.update(b["mix"])
    cyc_low += taken * P_REFILL
    seq_bound = fetched_bytes / FLASH_LINE_BYTES * FLASH_LINE_CYCLES
    cyc_high = max(cyc_low, seq_bound) + taken * FLASH_LINE_CYCLES
    cpi_low, cpi_high = cyc_low / total, cyc_high / total
    print(f"{'instructions':>12} {'share':>6}  function (self)")
    for name, n in per_fn.most_common(top):
        print(f"{n:12d} {100.0 * n / total:5.1f}%  {name}")
    print(f"{total:12d} 100.0%  total")
    fp = sum(v for k, v in mix.items() if k.startswith("v"))
    ls = sum(v for k, v in mix.items() if k.startswith(("ldr", "str", "ldm", "stm", "push",
                                                          "pop", "vldr", "vstr", "vldm",
                                                          "vstm", "vpush", "vpop")))
    print(f"mix: FPU (incl. VLDR/VSTR) {100.0 * fp / total:.0f} %, loads/stores {100.0 * ls / total:.0f} %, "
          f"taken branches {100.0 * taken / total:.1f} %; VDIV {mix['vdiv']}, "
          f"VSQRT {mix['vsqrt']}")
    print(f"cycles per instruction: {cpi_low:.2f} (zero wait states) .. {cpi_high:.2f} "
          f"(flash 5 WS, every taken branch missing the ART cache)")
    if json_out:
        with open(json_out, "w", encoding="utf-8") as f:
            json.dump({"instructions": total, "cpi_low": round(cpi_low, 3),
                       "cpi_high": round(cpi_high, 3), "taken_branches": taken,
                       "top": per_fn.most_common(top)}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
