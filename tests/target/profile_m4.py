#!/usr/bin/env python3
"""Where the instructions of the control step go, and what they cost in cycles: a per-function
profile (inclusive and exclusive, per call of a root function) and an instruction-mix cycle
estimate, from QEMU's own trace.

Runs the benchmark image under qemu-system-arm with -d in_asm,exec,nochain: in_asm gives the guest
instructions of every translated block, exec (with chaining off) logs every block executed. Each
execution is attributed to the function that contains the block (symbol table of the ELF, from
nm). A call stack is rebuilt from the sequence of blocks: a block at a function's entry address
is a call (or a tail call), a block in a function already on the stack is a return to it. This is
exact for code without recursion (the core has none; the purity checks prove it) and without
longjmp. The SysTick calibration loop (`spin`) is left out.

With a root function (--root, default pcw_ctrl_step), the table is per call of the root:
`incl` is every instruction executed while the function was on the stack, `self` those in its own
body; `calls` is how often it was entered per root call. The heaviest single root call is shown
too (--worst), since a control loop is budgeted by its worst step. The cycle estimate prices the
root's own executed instructions (the whole program without a root).

Cycle estimate (QEMU itself is not cycle accurate). Core cycles per instruction from the
Cortex-M4 TRM (ARM DDI 0439B, ch. 3.3) and its FPU chapter (ch. 7.2): data processing 1,
LDR/STR 2, LDM/STM/PUSH/POP/VLDM/VSTM/VPUSH/VPOP 1+N, SDIV/UDIV 7 (2..12), MUL/MLA 1/2,
branch taken 1+P with P = 2 (refill 1..3), not taken 1, TBB/TBH 2+P, VADD/VSUB/VMUL/VNEG/VABS/
VCMP/VCVT/VMOV 1, VMLA/VMLS/VFMA/VFMS/VNMLA/VNMLS 3, VDIV/VSQRT 14, VLDR/VSTR 2. Taken or not
is known from the trace (the next block does or does not start right after the branch).
 - "low": those core cycles with zero-wait-state memory.
 - "high": plus flash at 5 wait states with the ART accelerator assumed to miss on every taken
   branch (6 cycles to fetch the target's 128-bit line), and sequential code limited to one
   128-bit line per 6 cycles (prefetch). The truth on the board lies in between; the board's
   DWT cycle counter (make bench-board) is the real figure.

usage: profile_m4.py [--json OUT.json] [--root FN|--no-root] [--worst] [--nm NM]
                     QEMU_CMD... -- ELF [TOP]
"""
import argparse
import bisect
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
NM_RE = re.compile(r"^([0-9a-f]+) ([0-9a-f]+) ([tTwW]) (\S+)$")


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


class Symbols:
    """Functions of the ELF: address -> canonical name, and the set of entry addresses."""

    def __init__(self, nm, elf):
        out = subprocess.run([nm, "-S", "--defined-only", elf], capture_output=True, text=True,
                             check=True).stdout
        by_addr = collections.defaultdict(list)
        size = {}
        for line in out.splitlines():
            m = NM_RE.match(line.strip())
            if not m:
                continue
            addr = int(m.group(1), 16) & ~1
            by_addr[addr].append(m.group(4))
            size[addr] = max(size.get(addr, 0), int(m.group(2), 16))
        self.starts = sorted(by_addr)
        # aliases (__aeabi_fadd = __addsf3 ...): prefer the name without __aeabi_, then the shortest
        self.names = {a: sorted(v, key=lambda s: (s.startswith("__aeabi_"), len(s), s))[0]
                      for a, v in by_addr.items()}
        self.ends = {a: a + size[a] for a in self.starts}

    def lookup(self, pc):
        """(function start, name) of the function containing pc, or (None, None)."""
        i = bisect.bisect_right(self.starts, pc) - 1
        if i < 0:
            return None, None
        a = self.starts[i]
        if pc >= self.ends[a] and self.ends[a] > a:
            return None, None
        return a, self.names[a]


def run_trace(qemu, elf, log):
    r = subprocess.run(qemu + ["-d", "in_asm,exec,nochain", "-D", log, "-kernel", elf],
                       capture_output=True, text=True, timeout=300, check=False)
    if r.returncode != 0:
        print(r.stdout + r.stderr)
        return False
    return True


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", help="write the summary (instructions, CPI, table) here")
    ap.add_argument("--root", default="pcw_ctrl_step",
                    help="report per call of this function (default: pcw_ctrl_step)")
    ap.add_argument("--no-root", action="store_true", help="flat profile of the whole program")
    ap.add_argument("--worst", action="store_true",
                    help="also print the split of the heaviest single call of the root")
    ap.add_argument("--nm", default="arm-none-eabi-nm", help="nm of the toolchain")
    if "--" not in argv:
        ap.print_help()
        sys.exit(2)
    i = argv.index("--")
    opts, qemu_rest = [], argv[:i]
    # options come first, the QEMU command line after them
    while qemu_rest and qemu_rest[0].startswith("--"):
        opt = qemu_rest.pop(0)
        opts.append(opt)
        if opt in ("--json", "--root", "--nm") and qemu_rest:
            opts.append(qemu_rest.pop(0))
    a = ap.parse_args(opts)
    rest = argv[i + 1:]
    a.qemu = qemu_rest
    a.elf = rest[0]
    a.top = int(rest[1]) if len(rest) > 1 else 25
    if a.no_root:
        a.root = None
    return a


def main(argv):
    a = parse_args(argv[1:])
    syms = Symbols(a.nm, a.elf)
    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "trace.log")
        if not run_trace(a.qemu, a.elf, log):
            return 1
        blocks = {}  # start pc -> block
        stack = []   # function starts, outermost first
        incl = collections.Counter()   # per function name, while inside the root
        excl = collections.Counter()
        calls = collections.Counter()
        mix = collections.Counter()
        root_calls = 0
        cur_call = None                # Counter of incl for the running root call
        worst = (0, None, None)        # (instructions, incl split, self split)
        cur_self = None
        cur = None
        prev_end, prev_branch = None, False
        cyc_low = taken = fetched_bytes = total = 0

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
                if not m:
                    continue
                close(cur)
                cur = None
                pc = int(m.group(1), 16)
                b = blocks.get(pc)
                if b is None:
                    continue
                fstart, fname = syms.lookup(pc)
                if fstart is None:
                    fstart, fname = pc, m.group(2) or hex(pc)
                # call stack: entry of a function not on top = call; a function on the stack =
                # return to it; anything else (a jump into another function) = tail call
                if pc == fstart and (not stack or stack[-1] != fstart):
                    stack.append(fstart)
                    entered = True
                elif fstart in stack:
                    while stack[-1] != fstart:
                        stack.pop()
                    entered = False
                else:
                    stack.append(fstart)
                    entered = True
                names = [syms.names.get(s, hex(s)) for s in stack]
                if fname.startswith("spin"):
                    prev_end, prev_branch = b["end"], b["branch"]
                    continue
                in_root = a.root is None or a.root in names
                if a.root is not None and entered and fname == a.root:
                    root_calls += 1
                    if cur_call is not None and sum(cur_self.values()) > worst[0]:
                        worst = (sum(cur_self.values()), cur_call, cur_self)
                    cur_call, cur_self = collections.Counter(), collections.Counter()
                if not in_root:
                    prev_end, prev_branch = b["end"], False
                    continue
                if prev_branch and prev_end is not None and pc != prev_end:
                    taken += 1
                prev_end, prev_branch = b["end"], b["branch"]
                n = b["n"]
                if entered:
                    calls[fname] += 1
                excl[fname] += n
                first = 0 if a.root is None else names.index(a.root)
                for nm_ in set(names[first:]):
                    incl[nm_] += n
                if cur_call is not None:
                    cur_self[fname] += n
                    for nm_ in set(names[first:]):
                        cur_call[nm_] += n
                total += n
                cyc_low += b["cyc"]
                fetched_bytes += b["end"] - b["pc"]
                mix.update(b["mix"])
        if cur_call is not None and sum(cur_self.values()) > worst[0]:
            worst = (sum(cur_self.values()), cur_call, cur_self)
    if total == 0:
        print(f"profile_m4: nothing executed under {a.root}")
        return 1
    cyc_low += taken * P_REFILL
    seq_bound = fetched_bytes / FLASH_LINE_BYTES * FLASH_LINE_CYCLES
    cyc_high = max(cyc_low, seq_bound) + taken * FLASH_LINE_CYCLES
    cpi_low, cpi_high = cyc_low / total, cyc_high / total
    div = root_calls if a.root is not None and root_calls else 1
    rows = sorted(incl, key=lambda k: (-incl[k], k))[:a.top]
    if a.root is not None:
        print(f"per call of {a.root} ({root_calls} calls; instructions, QEMU -icount)")
    print(f"{'incl':>9} {'self':>9} {'calls':>7}  function")
    for name in rows:
        print(f"{incl[name] / div:9.0f} {excl[name] / div:9.0f} {calls[name] / div:7.2f}  {name}")
    print(f"{total / div:9.0f} {'':9} {'':7}  total")
    if a.worst and worst[1] is not None:
        wi, ws = worst[1], worst[2]
        print(f"heaviest single call of {a.root}: {worst[0]} instructions")
        print(f"{'incl':>9} {'self':>9}  function")
        for name in sorted(wi, key=lambda k: (-wi[k], k))[:a.top]:
            print(f"{wi[name]:9d} {ws[name]:9d}  {name}")
    fp = sum(v for k, v in mix.items() if k.startswith("v"))
    fp_arith = sum(v for k, v in mix.items()
                   if k.startswith("v") and not k.startswith(("vldr", "vstr", "vldm", "vstm",
                                                              "vpush", "vpop", "vmov", "vmrs",
                                                              "vmsr")))
    ls = sum(v for k, v in mix.items() if k.startswith(("ldr", "str", "ldm", "stm", "push",
                                                          "pop", "vldr", "vstr", "vldm",
                                                          "vstm", "vpush", "vpop")))
    print(f"mix: FPU (incl. VLDR/VSTR) {100.0 * fp / total:.0f} %, FP arithmetic "
          f"{100.0 * fp_arith / total:.0f} %, loads/stores {100.0 * ls / total:.0f} %, "
          f"taken branches {100.0 * taken / total:.1f} %; VDIV {mix['vdiv'] / div:.1f}, "
          f"VSQRT {mix['vsqrt'] / div:.1f} per call")
    print(f"cycles per instruction: {cpi_low:.2f} (zero wait states) .. {cpi_high:.2f} "
          f"(flash 5 WS, every taken branch missing the ART cache)")
    if a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump({"root": a.root, "root_calls": root_calls,
                       "instructions": total, "instructions_per_call": round(total / div, 1),
                       "cpi_low": round(cpi_low, 3), "cpi_high": round(cpi_high, 3),
                       "taken_branches": taken,
                       "top": [[k, round(incl[k] / div, 1), round(excl[k] / div, 1),
                                round(calls[k] / div, 2)] for k in rows]}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
