#!/usr/bin/env python3
"""Worst-case stack depth of the firmware, checked against a budget.

Our own code: the per-function frames and call edges from gcc -fcallgraph-info=su (.ci files,
one per object; the same numbers as -fstack-usage's .su). Library code (newlib's libm/libc,
libgcc), which is not compiled with those flags: frames and call edges from the linked ELF's
disassembly (push / vpush / sub sp at the function's entry, bl / b.w to other symbols).

Roots: Reset_Handler (thread mode, including main) and every interrupt or exception handler in the
vector table. Handlers are assumed to nest on each other (conservative: in the firmware they use
four NVIC levels), each adding an exception frame with FPU state (26 words + alignment,
PM0214 §2.3.7). Fails on recursion, on unbounded (dynamic) frames, on indirect calls, on functions
whose frame is unknown, and when the total exceeds the budget.
"""
import argparse
import re
import subprocess
import sys
from collections import defaultdict

FRAME_FP = 108  # 26 words (R0-R3, R12, LR, PC, xPSR, S0-S15, FPSCR, reserved) + 4 B alignment


def parse_ci(paths):
    frames, edges, qual = {}, defaultdict(set), {}
    node_re = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
    edge_re = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
    for path in paths:
        with open(path, encoding="utf-8") as f:
            for line in f:
                m = node_re.search(line)
                if m:
                    title, label = m.group(1), m.group(2)
                    s = re.search(r"\\n(\d+) bytes \(([a-z,]+)\)", label)
                    if s:
                        frames[title] = int(s.group(1))
                        qual[title] = s.group(2)
                    continue
                m = edge_re.search(line)
                if m:
                    edges[m.group(1)].add(m.group(2))
    return frames, edges, qual


def short(title):
    return title.rsplit(":", 1)[-1]


def parse_elf(objdump, elf):
    """Frame size and call targets of every function in the ELF, from its disassembly."""
    out = subprocess.run([objdump, "-d", "--no-show-raw-insn", elf], check=True,
                         capture_output=True, text=True).stdout
    funcs = {}
    cur = None
    head_re = re.compile(r"^[0-9a-f]+ <([^>]+)>:$")
    for line in out.splitlines():
        m = head_re.match(line)
        if m:
            cur = {"frame": 0, "calls": set(), "n": 0, "indirect": False}
            funcs[m.group(1)] = cur
            continue
        if cur is None or "\t" not in line:
            continue
        ins = line.split("\t", 1)[1].strip()
        cur["n"] += 1
        op = ins.split()[0] if ins else ""
        if cur["n"] <= 24:  # prologue window
            m = re.match(r"(push|stmdb)(\.w)?\s+(sp!,\s*)?\{([^}]*)\}", ins)
            if m:
                cur["frame"] += 4 * count_regs(m.group(4))
            m = re.match(r"vpush\s+\{([^}]*)\}", ins)
            if m:
                cur["frame"] += 4 * count_regs(m.group(1)) * (2 if "d" in m.group(1) else 1)
            m = re.match(r"sub(w|\.w)?\s+sp,\s*(sp,\s*)?#(\d+)", ins)
            if m:
                cur["frame"] += int(m.group(3))
        if op in ("bl", "b.w", "b") or op.startswith("b.") or op.startswith("bl"):
            m = re.search(r"<([^>+]+)>", ins)
            if m and op in ("bl", "b.w", "b"):
                cur["calls"].add(m.group(1))
        if op in ("blx",) and "<" not in ins:
            cur["indirect"] = True
    for name, f in funcs.items():
        f["calls"].discard(name)  # local branches within the function
    return funcs


def count_regs(reglist):
    n = 0
    for part in reglist.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-")
            n += int(b.strip()[1:]) - int(a.strip()[1:]) + 1
        elif part:
            n += 1
    return n


def vector_handlers(objdump, elf):
    out = subprocess.run([objdump, "-s", "-j", ".isr_vector", elf], check=True,
                         capture_output=True, text=True).stdout
    words = []
    for line in out.splitlines()[4:]:
        parts = line.split()
        for w in parts[1:5]:
            if re.fullmatch(r"[0-9a-f]{8}", w):
                words.append(int.from_bytes(bytes.fromhex(w), "little"))
    syms = subprocess.run([objdump, "-t", elf], check=True, capture_output=True,
                          text=True).stdout
    by_addr = defaultdict(list)
    for line in syms.splitlines():
        p = line.split()
        if len(p) >= 6 and p[-3] == ".text" and "F" in p[2:4]:
            by_addr[int(p[0], 16)].append(p[-1])
    handlers = set()
    for w in words[1:]:
        if w == 0:
            continue
        names = by_addr.get(w & ~1, [])
        # Several weak aliases share Default_Handler's address: keep one name per address.
        if names:
            handlers.add(sorted(names, key=lambda n: (n != "Default_Handler", n))[0])
    return handlers


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--elf", required=True)
    ap.add_argument("--objdump", default="arm-none-eabi-objdump")
    ap.add_argument("--budget", type=int, required=True)
    ap.add_argument("--out")
    ap.add_argument("ci", nargs="+")
    a = ap.parse_args()

    frames, edges, qual = parse_ci(a.ci)
    elf = parse_elf(a.objdump, a.elf)
    linked = set(elf)
    errors = []

    # Map every .ci title to a name; static functions keep their file-qualified title.
    def frame_of(node):
        if node in frames:
            if qual.get(node) not in ("static", "dynamic,bounded"):
                errors.append(f"{short(node)}: frame is {qual.get(node)}")
            return frames[node]
        if node in elf:
            return elf[node]["frame"]
        return None

    def callees(node):
        if node in frames:
            return edges.get(node, set())
        if node in elf:
            if elf[node]["indirect"]:
                errors.append(f"{node}: indirect call (library), not bounded")
            return {c for c in elf[node]["calls"] if c in elf}
        return set()

    alias = {"__builtin_memcpy": "memcpy", "__builtin_memset": "memset"}
    memo, path_of, best = {}, {}, {}
    onstack = set()

    def relax(parent, child):
        b, c = best.get(parent, (0, None))
        if c is None or memo[child] > b:
            best[parent] = (memo[child], child)

    # Iterative post-order DFS: the tool itself needs no recursion either.
    def depth(root):
        if root in memo:
            return memo[root]
        stack = [(root, iter(sorted(callees(root))))]
        onstack.add(root)
        while stack:
            node, it = stack[-1]
            child = next(it, None)
            if child is None:
                stack.pop()
                onstack.discard(node)
                f = frame_of(node)
                if f is None:
                    if short(node) in linked:
                        errors.append(f"{node}: no frame information")
                    f = 0  # not linked: inlined everywhere or dropped by --gc-sections
                b, c = best.get(node, (0, None))
                memo[node] = f + b
                path_of[node] = [node] + (path_of[c] if c is not None else [])
                if stack:
                    relax(stack[-1][0], node)
                continue
            child = alias.get(child, child)
            if child == "__indirect_call":
                errors.append(f"{short(node)}: indirect call")
                continue
            if child in onstack:
                errors.append(f"recursion: {short(node)} -> {short(child)}")
                continue
            if child in memo:
                relax(node, child)
                continue
            onstack.add(child)
            stack.append((child, iter(sorted(callees(child)))))
        return memo[root]

    handlers = vector_handlers(a.objdump, a.elf)
    lines = []
    main_depth = depth("Reset_Handler")
    lines.append(f"thread  Reset_Handler -> main: {main_depth} B")
    lines.append("        worst path: " + " -> ".join(short(n) for n in path_of["Reset_Handler"]))
    total = main_depth
    for h in sorted(handlers - {"Reset_Handler"}):
        d = depth(h)
        total += d + FRAME_FP
        lines.append(f"handler {h}: {d} B + {FRAME_FP} B exception frame")
        if len(path_of[h]) > 1:
            lines.append("        worst path: " + " -> ".join(short(n) for n in path_of[h]))
    lines.append(f"worst case (all handlers nested on the deepest thread path): {total} B "
                 f"of {a.budget} B budget ({100.0 * total / a.budget:.0f} %)")
    for e in sorted(set(errors)):
        lines.append("ERROR: " + e)
    text = "\n".join(lines)
    print(text)
    if a.out:
        with open(a.out, "w", encoding="utf-8") as f:
            f.write(text + "\n")
    if errors:
        return 1
    if total > a.budget:
        print(f"FAIL: worst-case stack {total} B exceeds the budget of {a.budget} B")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
