#!/usr/bin/env python3
"""Flash and RAM use of firmware builds, from their linker maps, against the part's limits.

  firmware_memory.py MAP [MAP ...]

For each map (GNU ld's -Map output): the memory regions (its "Memory
Configuration"), every output section's size, placed by its run address
(RAM) and its load address (FLASH: code, constants, and .data's initial
values), and the stack's room: what RAM leaves above .data and .bss. A build
passes when its flash fits the FLASH region and its RAM leaves at least the
linker script's _min_stack_bytes for the stack. Prints one markdown row per
build (docs/hardware.md, "Memory"); exits 1 naming the build and the region
that is over.
"""
import re
import sys

SECTION = re.compile(r"^(\.[A-Za-z_][\w.]*)\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)(?:\s+load address 0x([0-9a-f]+))?\s*$")
SECTION_NAME_ONLY = re.compile(r"^(\.[A-Za-z_][\w.]*)\s*$")
SECTION_REST = re.compile(r"^\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)(?:\s+load address 0x([0-9a-f]+))?\s*$")
REGION = re.compile(r"^(\w+)\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)")
MIN_STACK = re.compile(r"^\s+0x([0-9a-f]+)\s+_min_stack_bytes = ")
# Sections that take no room on the part (debug info, attributes, comments).
NOT_ON_TARGET = re.compile(r"^\.(debug|comment|ARM\.attributes|stab|note)")


def parse(text):
    """Returns (regions {name: (origin, length)}, sections [(name, vma, size, lma)], min_stack)."""
    lines = text.splitlines()
    regions = {}
    try:
        start = lines.index("Memory Configuration")
    except ValueError:
        raise ValueError("no 'Memory Configuration' in the map: is it GNU ld's -Map output?")
    for line in lines[start + 1:]:
        if line.startswith("Linker script and memory map"):
            break
        m = REGION.match(line)
        if m and m.group(1) not in ("Name",) and not line.startswith("*default*"):
            regions[m.group(1)] = (int(m.group(2), 16), int(m.group(3), 16))
    sections = []
    min_stack = 0
    pending = None
    for line in lines:
        m = MIN_STACK.match(line)
        if m:
            min_stack = int(m.group(1), 16)
        if pending is not None:
            m = SECTION_REST.match(line)
            if m:
                sections.append((pending, int(m.group(1), 16), int(m.group(2), 16),
                                 int(m.group(3), 16) if m.group(3) else None))
            pending = None
            continue
        m = SECTION.match(line)
        if m:
            sections.append((m.group(1), int(m.group(2), 16), int(m.group(3), 16),
                             int(m.group(4), 16) if m.group(4) else None))
            continue
        m = SECTION_NAME_ONLY.match(line)
        if m:
            pending = m.group(1)  # a long name: its address and size on the next line
    sections = [s for s in sections if not NOT_ON_TARGET.match(s[0]) and s[2] > 0]
    return regions, sections, min_stack


def region_of(regions, address):
    for name, (origin, length) in regions.items():
        if origin <= address < origin + length:
            return name
    return None


def usage(text):
    regions, sections, min_stack = parse(text)
    for needed in ("FLASH", "RAM"):
        if needed not in regions:
            raise ValueError(f"the map has no {needed} region (found {', '.join(regions)})")
    flash = ram = 0
    for name, vma, size, lma in sections:
        if region_of(regions, vma) == "RAM":
            ram += size
            if lma is not None and region_of(regions, lma) == "FLASH" and name != ".bss":
                flash += size  # initial values, copied at reset
        elif region_of(regions, vma) == "FLASH":
            flash += size
    return {
        "flash": flash, "flash_limit": regions["FLASH"][1],
        "ram": ram, "ram_limit": regions["RAM"][1], "min_stack": min_stack,
    }


def kib(n):
    return f"{n / 1024:.1f} KiB"


def main(argv):
    if not argv:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    failed = []
    print("| build | flash used / limit | RAM used / limit | stack room (min) |")
    print("|---|---|---|---|")
    for path in argv:
        try:
            with open(path) as f:
                u = usage(f.read())
        except (OSError, ValueError) as e:
            print(f"firmware_memory: {path}: {e}", file=sys.stderr)
            return 2
        stack = u["ram_limit"] - u["ram"]
        name = path.rsplit("/", 1)[-1].removesuffix(".map")
        print(f"| {name} | {kib(u['flash'])} / {kib(u['flash_limit'])} "
              f"({100 * u['flash'] / u['flash_limit']:.1f} %) | {kib(u['ram'])} / "
              f"{kib(u['ram_limit'])} ({100 * u['ram'] / u['ram_limit']:.1f} %) | "
              f"{kib(stack)} ({kib(u['min_stack'])}) |")
        if u["flash"] > u["flash_limit"]:
            failed.append(f"{path}: flash {u['flash']} B over the part's {u['flash_limit']} B")
        if stack < u["min_stack"]:
            failed.append(f"{path}: RAM {u['ram']} B leaves {stack} B of stack, under the "
                          f"{u['min_stack']} B the linker script asks (_min_stack_bytes)")
    for f in failed:
        print(f"firmware_memory: {f}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
