"""The platform table of the native build (hosm.builder.platforms), without compiling: names,
folders per FMI version, the universal Mach-O layout. (The binaries themselves:
tests/test_native_platforms.py.)"""
import struct

import pytest

from hosm.builder import platforms
from hosm.builder.platforms import PlatformError


def test_select_names_keys_folders_host_and_all():
    assert [p.key for p in platforms.select("all")] == list(platforms.PLATFORMS)
    assert [p.key for p in platforms.select("darwin64")] == ["x86_64-darwin", "aarch64-darwin"]
    assert [p.key for p in platforms.select("win64,linux64")] == ["x86_64-linux",
                                                                  "x86_64-windows"]
    assert platforms.select("host") == [platforms.host()]
    with pytest.raises(PlatformError, match=r"platform 'win32': expected one of all, host, "):
        platforms.select("win32")


def test_folders_of_fmi2_and_fmi3():
    every = platforms.select("all")
    fmi2 = platforms.folders(every, 2)
    assert list(fmi2) == ["linux64", "aarch64-linux", "win64", "darwin64"]
    assert len(fmi2["darwin64"]) == 2  # one universal file for both Macs
    assert list(platforms.folders(every, 3)) == list(platforms.PLATFORMS)


def _thin(cputype, size):
    return struct.pack("<IIi", 0xFEEDFACF, cputype, 0) + b"\x01" * (size - 12)


def test_universal_layout():
    arm, intel = _thin(0x0100000C, 5000), _thin(0x01000007, 7000)
    fat = platforms.universal([arm, intel])
    magic, n = struct.unpack_from(">II", fat)
    assert (magic, n) == (0xCAFEBABE, 2)
    slices = [struct.unpack_from(">IIIII", fat, 8 + 20 * i) for i in range(2)]
    # Intel first (page 2^12), then ARM (2^14), each at a multiple of its page
    assert [(c, o, s, a) for c, _, o, s, a in slices] == [
        (0x01000007, 4096, 7000, 12), (0x0100000C, 16384, 5000, 14)]
    assert fat[4096:4096 + 7000] == intel and fat[16384:] == arm
    assert platforms.macho_cputypes(fat) == {0x01000007, 0x0100000C}
    assert platforms.holds(platforms.PLATFORMS["aarch64-darwin"], fat)
    assert not platforms.holds(platforms.PLATFORMS["aarch64-darwin"], intel)
    with pytest.raises(PlatformError, match="not a 64-bit Intel or ARM Mach-O"):
        platforms.universal([b"\x7fELF" + b"\0" * 60])
