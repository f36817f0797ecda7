#!/usr/bin/python3
"""Generates tests/data/golden/log_imu.csv: IMU and attitude samples of the
shared real logs, decoded here independently of the C++ readers.

Run with Debian's python3-scipy, from the repository, with the shared data
beside it (../shared/data, SOURCES.md):
    /usr/bin/python3 scripts/gen_golden_log_imu.py
The C++ test (tests/readers/imu_test.cc) reads the file and needs no Python.

The decoders below follow the published formats (PX4 "ULog File Format";
ArduPilot DataFlash: FMT messages 0x80 of 89 bytes, messages framed by
A3 95 <type>) with nothing but the struct module; the attitude quaternions
of the IMU channel (world ENU, z up, from body FRD) come from scipy's
Rotation: R_enu_ned * R_ned_frd, R_ned_frd the ZYX Euler angles (DataFlash
XKF1 Roll/Pitch/Yaw in degrees) or PX4's own q (w, x, y, z).

Each row: file,topic,instance,index,t_s,v0,v1,v2,v3,v4,v5 where for an IMU
sample v0..v5 are ax,ay,az,wx,wy,wz as logged (m/s^2, rad/s, FRD) and for
an attitude row (topic "attitude_enu") v0..v3 are qw,qx,qy,qz, world z up,
of the velocity sample at t_s (sign as scipy gives it, w >= 0).
"""
import os
import struct

import numpy as np
from scipy.spatial.transform import Rotation

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
DATA = os.path.join(ROOT, "..", "shared", "data")
OUT = os.path.join(ROOT, "tests", "data", "golden", "log_imu.csv")

# NED -> ENU: x and y swapped, z negated.
R_ENU_NED = Rotation.from_matrix([[0, 1, 0], [1, 0, 0], [0, 0, -1]])


def enu_quaternion(r_ned_frd):
    x, y, z, w = (R_ENU_NED * r_ned_frd).as_quat()
    q = np.array([w, x, y, z])
    return q if q[0] >= 0 else -q


# --- DataFlash -------------------------------------------------------------
DF_SIZES = {"b": 1, "B": 1, "h": 2, "H": 2, "i": 4, "I": 4, "f": 4, "d": 8,
            "n": 4, "N": 16, "Z": 64, "c": 2, "C": 2, "e": 4, "E": 4, "L": 4,
            "M": 1, "q": 8, "Q": 8, "a": 64}
DF_STRUCT = {"b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I",
             "f": "f", "d": "d", "n": "4s", "N": "16s", "Z": "64s", "c": "h",
             "C": "H", "e": "i", "E": "I", "L": "i", "M": "B", "q": "q",
             "Q": "Q", "a": "64s"}
DF_SCALE = {"c": 0.01, "C": 0.01, "e": 0.01, "E": 0.01, "L": 1e-7}


def read_dataflash(path, names):
    data = open(path, "rb").read()
    formats = {0x80: ("FMT", 89, None, None)}
    out = {n: [] for n in names}
    pos = 0
    while pos + 3 <= len(data):
        if data[pos] != 0xA3 or data[pos + 1] != 0x95 or data[pos + 2] not in formats:
            pos += 1
            continue
        mtype = data[pos + 2]
        name, length, fmt, cols = formats[mtype]
        if pos + length > len(data):
            break
        body = data[pos + 3:pos + length]
        if mtype == 0x80:
            t, ln = body[0], body[1]
            nm = body[2:6].split(b"\0")[0].decode()
            f = body[6:22].split(b"\0")[0].decode()
            c = body[22:86].split(b"\0")[0].decode().split(",")
            formats[t] = (nm, ln, f, c)
        elif name in out:
            values = struct.unpack("<" + "".join(DF_STRUCT[ch] for ch in fmt),
                                   body[:sum(DF_SIZES[ch] for ch in fmt)])
            row = {}
            for ch, col, v in zip(fmt, cols, values):
                row[col] = v * DF_SCALE.get(ch, 1)
            out[name].append(row)
        pos += length
    return out


# --- ULog ------------------------------------------------------------------
UL_SIZES = {"int8_t": 1, "uint8_t": 1, "bool": 1, "char": 1, "int16_t": 2,
            "uint16_t": 2, "int32_t": 4, "uint32_t": 4, "float": 4,
            "int64_t": 8, "uint64_t": 8, "double": 8}


def read_ulog(path, topics):
    data = open(path, "rb").read()
    pos = 16
    formats, subs = {}, {}
    out = {t: [] for t in topics}
    while pos + 3 <= len(data):
        size, mtype = struct.unpack_from("<HB", data, pos)
        body = data[pos + 3:pos + 3 + size]
        pos += 3 + size
        if len(body) < size:
            break
        if mtype == ord("F"):
            name, fields = body.decode().split(":", 1)
            formats[name] = [f.split(" ") for f in fields.split(";") if f]
        elif mtype == ord("A"):
            multi_id, msg_id = struct.unpack_from("<BH", body, 0)
            subs[msg_id] = (body[3:].decode(), multi_id)
        elif mtype == ord("D"):
            msg_id = struct.unpack_from("<H", body, 0)[0]
            if msg_id not in subs or subs[msg_id][0] not in out:
                continue
            name, multi_id = subs[msg_id]
            offset, row = 2, {}
            for ftype, fname in formats[name]:
                n = 1
                if "[" in ftype:
                    ftype, n = ftype[:-1].split("[")
                    n = int(n)
                size1 = UL_SIZES[ftype]
                if ftype == "float":
                    row[fname] = struct.unpack_from("<%df" % n, body, offset)
                elif ftype == "uint64_t":
                    row[fname] = struct.unpack_from("<%dQ" % n, body, offset)
                offset += size1 * n
            out[name].append((multi_id, row))
    return out


def main():
    rows = []
    # ArduPilot: IMU instance 0 (column I) and XKF1 core 0's own attitude.
    ap = "ardupilot_sitl_gps_spoof/00000001.BIN"
    df = read_dataflash(os.path.join(DATA, ap), ["IMU", "XKF1"])
    imu0 = [r for r in df["IMU"] if r["I"] == 0]
    for k in [0, 1, 2, 500, 1000]:
        r = imu0[k]
        rows.append((ap, "IMU", 0, k, r["TimeUS"] * 1e-6, r["AccX"], r["AccY"], r["AccZ"],
                     r["GyrX"], r["GyrY"], r["GyrZ"]))
    xkf0 = [r for r in df["XKF1"] if r["C"] == 0]
    for k in [50, 300, 600]:
        r = xkf0[k]
        ned = Rotation.from_euler("ZYX", [r["Yaw"], r["Pitch"], r["Roll"]], degrees=True)
        q = enu_quaternion(ned)
        rows.append((ap, "attitude_enu", 0, k, r["TimeUS"] * 1e-6, *q, 0.0, 0.0))
    # PX4: sensor_combined and vehicle_attitude (exact at its own stamps).
    px = "px4_ulog_pyulog/sample_logging_tagged_and_default_params.ulg"
    ul = read_ulog(os.path.join(DATA, px), ["sensor_combined", "vehicle_attitude"])
    sc = [r for m, r in ul["sensor_combined"] if m == 0]
    for k in [0, 1, 1000, 2000]:
        r = sc[k]
        a, g = r["accelerometer_m_s2"], r["gyro_rad"]
        rows.append((px, "sensor_combined", 0, k, r["timestamp"][0] * 1e-6, *a, *g))
    va = [r for m, r in ul["vehicle_attitude"] if m == 0]
    for k in [10, 800]:
        r = va[k]
        w, x, y, z = r["q"]
        q = enu_quaternion(Rotation.from_quat([x, y, z, w]))
        rows.append((px, "vehicle_attitude_enu", 0, k, r["timestamp"][0] * 1e-6, *q, 0.0, 0.0))
    with open(OUT, "w") as f:
        f.write("file,topic,instance,index,t_s,v0,v1,v2,v3,v4,v5\n")
        for row in rows:
            f.write("%s,%s,%d,%d,%.6f," % row[:5] + ",".join("%.9g" % v for v in row[5:]) + "\n")
    print("wrote", OUT, len(rows), "rows")


if __name__ == "__main__":
    main()
