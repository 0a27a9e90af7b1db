#!/usr/bin/env python3
"""Reader of a beeloop run's frames.bfl (run.record_frames: true; the layout is
in docs/recording.md, "frames.bfl", and core/include/beeloop/core/frame_log.hpp).

As a module:
    from beeloop_frames import read_frames
    log = read_frames("runs/hover/frames.bfl")
    log.width, log.height, log.loop_period_s, log.complete
    for r in log.records: r.phase, r.index, r.fresh, r.time_s, r.flow_x_px_per_s, ...
    log.image(i)   # record i's pixels as a height x width numpy uint8 array (None if lost)

From the shell:
    beeloop_frames.py FRAMES            a summary
    beeloop_frames.py FRAMES --dump     one line per record (used by the tests)
Exit 2 on a file that is not a frame log, with the byte offset that is wrong.
"""
import math
import os
import struct
import sys
from collections import Counter, namedtuple

MAGIC = b"BLFRAMES"
RECORD_MAGIC = b"FREC"
VERSION = 3
NO_FRAME_ATTITUDE_VERSION = 2  # 1.0 before the frame's own attitude; still read
PLANAR_VERSION = 1  # beeloop 0.x: psi, psi' and one torque; still read
HEADER = struct.Struct("<8sIIIIdQQdd")  # 64 bytes
RECORD = struct.Struct("<4sBBxxqdddddddddddddiIdddddddddddd")  # 224 bytes
RECORD_V2 = struct.Struct("<4sBBxxqdddddddddddddiIdddd")  # 160 bytes
PLANAR_RECORD = struct.Struct("<4sBBxxqdddddddiIdd")  # 96 bytes
PHASES = ("loop", "calibration_h", "calibration_v", "calibration_yaw")
MAX_SIDE = 4096

# orientation: (w, x, y, z), body to world; angular_velocity_radps and cmd_torque_body_Nm:
# (x_b, y_b, z_b). psi_rad, psidot_radps and cmd_torque_Nm are the planar projection (psi
# from Z to x_b about +Y, the rate and the torque about z_b; docs/frames.md).
# frame_orientation and frame_angular_velocity_radps: the attitude the flow was
# given, in the sensor's axes (before version 3: the same as the controller's).
Record = namedtuple("Record", "offset phase index fresh time_s exposure_time_s orientation "
                              "angular_velocity_radps flow_x_px_per_s flow_y_px_per_s "
                              "flow_confidence flow_valid_px cmd_thrust_N cmd_torque_body_Nm "
                              "psi_rad psidot_radps cmd_torque_Nm frame_orientation "
                              "frame_angular_velocity_radps")


def planar_psi(q):
    """atan2 of x_b's X and Z components (beeloop::PlanarPsi)."""
    w, x, y, z = q
    return math.atan2(2 * (x * y + w * z), 2 * (x * z - w * y))


def planar_orientation(psi):
    """The hover attitude turned by psi about +Y (beeloop::PlanarOrientation)."""
    c, s = math.cos(0.5 * psi), math.sin(0.5 * psi)
    h = (0.5, -0.5, -0.5, -0.5)
    a = (c, 0.0, s, 0.0)
    return (a[0] * h[0] - a[1] * h[1] - a[2] * h[2] - a[3] * h[3],
            a[0] * h[1] + a[1] * h[0] + a[2] * h[3] - a[3] * h[2],
            a[0] * h[2] - a[1] * h[3] + a[2] * h[0] + a[3] * h[1],
            a[0] * h[3] + a[1] * h[2] - a[2] * h[1] + a[3] * h[0])


class BadFrameLog(Exception):
    """Not a frame log, or a damaged one: the message names the byte."""


class FrameLog:
    def __init__(self, path):
        self.path = path
        with open(path, "rb") as f:
            self._bytes = f.read()
        b = self._bytes
        if len(b) < HEADER.size or b[:8] != MAGIC:
            self._bad(0, f"expected a beeloop frame log (magic \"BLFRAMES\", {HEADER.size} bytes "
                         f"of header), found {'a shorter file' if len(b) < HEADER.size else 'other bytes'}")
        (_, version, header_size, self.width, self.height, self.loop_period_s, count,
         index, focal_x, focal_y) = HEADER.unpack_from(b, 0)
        # Focal lengths of the frames in px; None when the sensor did not say (0 in the file).
        self.focal_x_px = focal_x if focal_x > 0 else None
        self.focal_y_px = focal_y if focal_y > 0 else None
        if version not in (VERSION, NO_FRAME_ATTITUDE_VERSION, PLANAR_VERSION):
            self._bad(8, f"expected version {VERSION} (or {NO_FRAME_ATTITUDE_VERSION}, without "
                         f"the frame's own attitude, or {PLANAR_VERSION}, a planar log of "
                         f"beeloop 0.x), found {version}")
        self.version = version
        self._layout = {VERSION: RECORD, NO_FRAME_ATTITUDE_VERSION: RECORD_V2}.get(
            version, PLANAR_RECORD)
        if header_size != HEADER.size:
            self._bad(12, f"expected a header of {HEADER.size} bytes, found {header_size}")
        if self.width > MAX_SIDE or self.height > MAX_SIDE:
            self._bad(16, f"expected an image of at most {MAX_SIDE}x{MAX_SIDE}, found "
                          f"{self.width}x{self.height}")
        self.complete = index != 0
        self.records = []
        # Where the records end: at the index, or at the end of an unfinished file.
        self._end = index if self.complete and index <= len(b) else len(b)
        if self.complete:
            if index < HEADER.size or index > len(b) or (len(b) - index) != 8 * count:
                self._bad(32, f"expected an index of {count} records at byte {index} ending the "
                              f"file, found a file of {len(b)} bytes")
            following = HEADER.size  # records follow each other, in order
            for i, (offset,) in enumerate(struct.iter_unpack("<Q", b[index:])):
                if offset < following:
                    self._bad(index + 8 * i, f"expected record {i} at byte {following} or later, "
                                             f"found {offset}")
                r = self._record(offset, walking=False)
                self.records.append(r)
                following = offset + self._layout.size + self._padded(self._pixels(r))
        else:
            offset = HEADER.size
            while True:
                r = self._record(offset, walking=True)
                if r is None:
                    break
                self.records.append(r)
                offset += self._layout.size + self._padded(self._pixels(r))

    def _bad(self, offset, what):
        raise BadFrameLog(f"{self.path}: byte {offset}: {what}")

    def _pixels(self, r):
        return self.width * self.height if r.fresh else 0

    @staticmethod
    def _padded(n):
        return (n + 7) & ~7

    def _record(self, offset, walking):
        b = self._bytes
        end = self._end
        layout = self._layout
        if offset < HEADER.size or offset > end or end - offset < layout.size:
            if walking:
                return None
            self._bad(offset, "expected a record here, found the end of the file")
        if layout is not PLANAR_RECORD:
            fields = layout.unpack_from(b, offset)
            (magic, phase, fresh, index, time_s, exposure, qw, qx, qy, qz, rx, ry, rz, exact_psi,
             fx, fy, conf, valid, pixels, thrust, tx, ty, tz) = fields[:23]
            orientation, rates, torque = (qw, qx, qy, qz), (rx, ry, rz), (tx, ty, tz)
            frame_orientation, frame_rates = (tuple(fields[23:27]), tuple(fields[27:30])) \
                if layout is RECORD else (orientation, rates)
            # The planar psi the orientation was made from, when the loop recorded one.
            psi = exact_psi if math.isfinite(exact_psi) else planar_psi(orientation)
        else:
            (magic, phase, fresh, index, time_s, exposure, psi, psidot, fx, fy, conf, valid,
             pixels, thrust, tz) = layout.unpack_from(b, offset)
            orientation = planar_orientation(psi) if math.isfinite(psi) else (math.nan,) * 4
            rates, torque = (0.0, 0.0, psidot), (0.0, 0.0, tz)
            frame_orientation, frame_rates = orientation, rates
        expected = self.width * self.height if fresh else 0
        if (magic != RECORD_MAGIC or phase >= len(PHASES) or fresh > 1 or pixels != expected
                or (fresh and expected == 0)):
            if walking:
                return None
            self._bad(offset, f"expected a record of phase < {len(PHASES)}, fresh 0 or 1 and "
                              f"{expected} pixel bytes, found phase {phase}, fresh {fresh} and "
                              f"{pixels} bytes")
        total = layout.size + self._padded(pixels)
        if end - offset < total:
            if walking:
                return None
            self._bad(offset, f"expected a record of {total} bytes, found {end - offset} to the end "
                              f"of the records")
        return Record(offset, PHASES[phase], index, bool(fresh), time_s, exposure, orientation,
                      rates, fx, fy, conf, valid, thrust, torque, psi, rates[2], torque[2],
                      frame_orientation, frame_rates)

    def image(self, i):
        """Record i's pixels (height x width, uint8), or None for a lost frame."""
        r = self.records[i]
        if not r.fresh:
            return None
        import numpy as np
        start = r.offset + self._layout.size
        return np.frombuffer(self._bytes, dtype=np.uint8, count=self.width * self.height,
                             offset=start).reshape(self.height, self.width)

    def pixel_sum(self, i):
        r = self.records[i]
        if not r.fresh:
            return 0
        start = r.offset + self._layout.size
        return sum(self._bytes[start:start + self.width * self.height])


def read_frames(path):
    return FrameLog(path)


def main(argv):
    if len(argv) not in (2, 3) or (len(argv) == 3 and argv[2] != "--dump"):
        print(f"usage: {os.path.basename(argv[0])} FRAMES [--dump]", file=sys.stderr)
        return 2
    try:
        log = read_frames(argv[1])
    except (OSError, BadFrameLog) as e:
        print(f"beeloop_frames: {e}", file=sys.stderr)
        return 2
    if len(argv) == 3:
        for i, r in enumerate(log.records):
            print(f"{r.phase} {r.index} {int(r.fresh)} {log.pixel_sum(i)} "
                  f"{r.flow_x_px_per_s:.17g} {r.flow_y_px_per_s:.17g} "
                  + " ".join(f"{c:.17g}" for c in r.orientation) + f" {r.cmd_thrust_N:.17g} "
                  + " ".join(f"{c:.17g}" for c in r.cmd_torque_body_Nm) + " "
                  + " ".join(f"{c:.17g}" for c in r.frame_orientation))
        return 0
    phases = Counter(r.phase for r in log.records)
    print(f"{log.path}: {len(log.records)} records ({'complete' if log.complete else 'unfinished'}), "
          f"{log.width}x{log.height} px, loop period {log.loop_period_s:g} s")
    for name in PHASES:
        if phases[name]:
            fresh = sum(1 for r in log.records if r.phase == name and r.fresh)
            print(f"  {name}: {phases[name]} frames, {fresh} fresh")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
