#!/usr/bin/env python3
"""Where the instructions of the control step go: a flat profile from QEMU's own trace.

Runs the benchmark image under qemu-system-arm with -d in_asm,exec,nochain: in_asm gives the
guest instructions of every translated block, exec (with chaining off) logs every block executed.
Each execution is attributed to the function that contains the block. The count includes the
benchmark's short set-up (a few thousand instructions) besides the measured steps; the
SysTick calibration loop is left out.

usage: profile_m4.py QEMU_CMD... -- ELF [TOP]
"""
import collections
import os
import re
import subprocess
import sys
import tempfile


def main(argv):
    if "--" not in argv:
        sys.stderr.write(__doc__)
        return 2
    i = argv.index("--")
    qemu, rest = argv[1:i], argv[i + 1:]
    elf = rest[0]
    top = int(rest[1]) if len(rest) > 1 else 25
    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "trace.log")
        r = subprocess.run(qemu + ["-d", "in_asm,exec,nochain", "-D", log, "-kernel", elf],
                           capture_output=True, text=True, timeout=300, check=False)
        if r.returncode != 0:
            print(r.stdout + r.stderr)
            return 1
        size = {}
        per_fn = collections.Counter()
        cur_pc, cur_n = None, 0
        exec_re = re.compile(r"^Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/[0-9a-f]+/[0-9a-f]+\] (\S*)")
        with open(log, encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.startswith("IN:"):
                    cur_pc, cur_n = None, 0
                    continue
                if line.startswith("0x") and ":" in line[:12]:
                    pc = int(line[:10], 16)
                    if cur_pc is None:
                        cur_pc = pc
                    cur_n += 1
                    size[cur_pc] = cur_n
                    continue
                m = exec_re.match(line)
                if m:
                    pc = int(m.group(1), 16)
                    per_fn[m.group(2) or hex(pc)] += size.get(pc, 0)
    # The benchmark's SysTick calibration loop is not part of the control step.
    for name in [n for n in per_fn if n.startswith("spin")]:
        del per_fn[name]
    total = sum(per_fn.values())
    print(f"{'instructions':>12} {'share':>6}  function (self, all executed code)")
    for name, n in per_fn.most_common(top):
        print(f"{n:12d} {100.0 * n / total:5.1f}%  {name}")
    print(f"{total:12d} 100.0%  total")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
