#!/usr/bin/env python3
"""Static checks of the linked firmware image against the STM32F405 vector table and memory map.

- The vector table is the first thing in flash (0x08000000) and has 16 + 82 entries.
- Entry 0 (initial SP) is the top of the stack region, inside CCM; entry 1 is Reset_Handler with
  the Thumb bit set; every non-zero entry is an odd (Thumb) address inside flash.
- The handlers the port implements (PVD, CAN1, TIM6) sit at their RM0090 Table 61 positions (an off-by-one in the
  table would route CAN interrupts to the wrong code).
- .data is loaded from flash and runs in SRAM; .stack and .ccm_bss are in CCM; nothing overlaps the
  end of its region.

usage: check_image.py --objdump arm-none-eabi-objdump ELF
"""
import argparse
import re
import subprocess
import sys

FLASH = (0x08000000, 1024 * 1024)
SRAM = (0x20000000, 128 * 1024)
CCM = (0x10000000, 64 * 1024)
N_VECTORS = 16 + 82
# RM0090 Table 61: device IRQ number -> handler the port provides.
EXPECTED = {1: "PVD_IRQHandler", 19: "CAN1_TX_IRQHandler", 20: "CAN1_RX0_IRQHandler", 21: "CAN1_RX1_IRQHandler",
            22: "CAN1_SCE_IRQHandler", 54: "TIM6_DAC_IRQHandler"}


def run(*cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def inside(addr, size, region):
    return region[0] <= addr and addr + size <= region[0] + region[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--objdump", default="arm-none-eabi-objdump")
    ap.add_argument("elf")
    a = ap.parse_args()
    errors = []

    sections = {}
    for line in run(a.objdump, "-h", a.elf).splitlines():
        p = line.split()
        if len(p) >= 7 and re.fullmatch(r"\d+", p[0]):
            sections[p[1]] = (int(p[2], 16), int(p[3], 16), int(p[4], 16))  # size, vma, lma
    syms = {}
    for line in run(a.objdump, "-t", a.elf).splitlines():
        p = line.split()
        if len(p) >= 5 and re.fullmatch(r"[0-9a-f]{8}", p[0]):
            syms.setdefault(p[-1], int(p[0], 16))
    by_addr = {}
    for name, addr in syms.items():
        by_addr.setdefault(addr, []).append(name)

    size, vma, _ = sections.get(".isr_vector", (0, 0, 0))
    if vma != FLASH[0] or size != 4 * N_VECTORS:
        errors.append(f".isr_vector at {vma:#x}, {size} B; want {FLASH[0]:#x}, {4 * N_VECTORS} B")
    words = []
    for line in run(a.objdump, "-s", "-j", ".isr_vector", a.elf).splitlines():
        p = line.split()
        if p and re.fullmatch(r"[0-9a-f]{7,8}", p[0]):
            for w in p[1:5]:
                if re.fullmatch(r"[0-9a-f]{8}", w):
                    words.append(int.from_bytes(bytes.fromhex(w), "little"))
    if len(words) != N_VECTORS:
        errors.append(f"read {len(words)} vector words, want {N_VECTORS}")
    else:
        if words[0] != syms.get("_estack") or not inside(words[0] - 8, 8, CCM):
            errors.append(f"initial SP {words[0]:#x} is not _estack inside CCM")
        if words[1] != (syms.get("Reset_Handler", -2) | 1):
            errors.append(f"reset vector {words[1]:#x} is not Reset_Handler | 1")
        for i, w in enumerate(words[1:], start=1):
            if w != 0 and (not (w & 1) or not inside(w & ~1, 2, FLASH)):
                errors.append(f"vector {i} = {w:#x} is not a Thumb address in flash")
        for irq, name in EXPECTED.items():
            got = by_addr.get(words[16 + irq] & ~1, [])
            if name not in got:
                errors.append(f"IRQ {irq}: vector points to {got or hex(words[16 + irq])}, "
                              f"want {name}")

    def region_check(name, region, lma_region=None):
        if name not in sections:
            errors.append(f"section {name} missing")
            return
        size, vma, lma = sections[name]
        if size and not inside(vma, size, region):
            errors.append(f"{name} [{vma:#x}, +{size}] outside its region")
        if lma_region and size and not inside(lma, size, lma_region):
            errors.append(f"{name} load address {lma:#x} not in flash")

    region_check(".text", FLASH)
    region_check(".data", SRAM, FLASH)
    region_check(".bss", SRAM)
    region_check(".stack", CCM)
    region_check(".ccm_bss", CCM)
    for e in errors:
        print("ERROR: " + e)
    if errors:
        return 1
    print(f"image check: {N_VECTORS} vectors, PVD/CAN1/TIM6 handlers at their RM0090 positions, "
          "SP in CCM, sections inside flash/SRAM/CCM")
    return 0


if __name__ == "__main__":
    sys.exit(main())
