#!/usr/bin/env python3
"""scripts/firmware_memory.py on linker maps written here, with sizes worked by hand."""
import os
import subprocess
import sys
import tempfile
import unittest

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts",
                      "firmware_memory.py")

MAP = """Archive member included to satisfy reference by file (symbol)

Memory Configuration

Name             Origin             Length             Attributes
FLASH            0x08000000         0x00001000         xr
RAM              0x20000000         0x00000400         xrw
*default*        0x00000000         0xffffffff

Linker script and memory map

                0x20000400                        _estack = (ORIGIN (RAM) + LENGTH (RAM))
                0x00000100                        _min_stack_bytes = 0x100

.isr_vector     0x08000000       0x40
.text           0x08000040      {text:#x}
.ARM.exidx      0x08000840        0x8
.data           0x20000000       0x20 load address 0x08000848
.a_very_long_section_name_for_ld
                0x20000020       0x10 load address 0x08000868
.bss            0x20000030      {bss:#x} load address 0x08000878
.ARM.attributes
                0x00000000       0x2e
.debug_info     0x00000000     0x9999
"""


def run(text):
    with tempfile.NamedTemporaryFile("w", suffix=".map", delete=False) as f:
        f.write(text)
    try:
        return subprocess.run([sys.executable, SCRIPT, f.name], capture_output=True, text=True)
    finally:
        os.unlink(f.name)


class FirmwareMemory(unittest.TestCase):
    def test_sizes_are_summed_by_region_and_load_address(self):
        # flash: 0x40 + 0x800 + 0x8 + 0x20 + 0x10 (.data and the long one's values) = 2168 B;
        # RAM: 0x20 + 0x10 + 0x200 = 560 B, leaving 464 B of stack (256 asked).
        r = run(MAP.format(text=0x800, bss=0x200))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("2.1 KiB / 4.0 KiB (52.9 %)", r.stdout)
        self.assertIn("0.5 KiB / 1.0 KiB (54.7 %)", r.stdout)
        self.assertIn("0.5 KiB (0.2 KiB)", r.stdout)

    def test_a_stack_under_the_minimum_fails_naming_it(self):
        r = run(MAP.format(text=0x800, bss=0x300))  # 816 B of RAM: 208 B of stack
        self.assertEqual(r.returncode, 1)
        self.assertIn("leaves 208 B of stack, under the 256 B", r.stderr)

    def test_flash_over_the_part_fails_naming_it(self):
        r = run(MAP.format(text=0x1000, bss=0x10))
        self.assertEqual(r.returncode, 1)
        self.assertIn("flash 4216 B over the part's 4096 B", r.stderr)

    def test_a_file_that_is_no_map_is_refused(self):
        r = run("not a map\n")
        self.assertEqual(r.returncode, 2)
        self.assertIn("no 'Memory Configuration'", r.stderr)


if __name__ == "__main__":
    unittest.main()
