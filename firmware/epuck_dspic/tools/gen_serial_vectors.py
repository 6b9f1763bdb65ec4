#!/usr/bin/env python3
"""Writes protocol/vectors/serial.vec from the readable exchange list below (protocol/serial.md).
An independent Python encoding of the protocol: the firmware test then checks the C core against it."""
import math
import struct
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE.parents[2] / "protocol" / "vectors" / "serial.vec"

TOK = {"cr": b"\r", "lf": b"\n", "nul": b"\0"}
GETTER = {"a": 6, "A": 12, "E": 4, "M": 6, "N": 16, "O": 16, "Q": 4, "u": 6, "y": 6}
SETTER = {"D": 4, "L": 2, "P": 4, "W": 3, "x": 2, "s": 2}
NUMERIC = {"a": 3, "c": 1, "e": 2, "i": 5, "m": 3, "n": 8, "o": 8, "q": 2, "u": 3,
           "#w": 2, "#e": 4}

HELP = [
    "A               Accelerometer",
    "B,#             Body led 0=off 1=on 2=inverse",
    "C               Selector position",
    "D,#,#           Set motor speed left,right (steps/s)",
    "E               Get motor speed left,right",
    "F,#             Front led 0=off 1=on 2=inverse",
    "H               Help",
    "I               Get camera parameter",
    "J,#,#,#,#[,#,#] Camera mode,width,height,zoom[,x,y]",
    "K               Calibrate proximity sensors",
    "L,#,#           Led 0-7 (other=all),0=off 1=on 2=inverse",
    "M               Floor sensors",
    "N               Proximity",
    "O               Ambient light",
    "P,#,#           Set step counters left,right",
    "Q               Get step counters left,right",
    "R               Reset e-puck",
    "S               Stop e-puck and turn off leds",
    "T,#             Sound (none fitted)",
    "U               Microphone amplitudes",
    "V               Version",
    "#W[,#]          Command watchdog timeout ms (0=off), trips",
    "#E              Error counters",
]
VERSION = ["v,Version 1.1.0 epuck-mas sercom", "HW version: FFFF"]
K_LINES = ["k, Starting calibration - Remove any object in sensors range",
           "k, Calibration finished"]

# IR test state: (ambient, reflected) per sensor; prox = min(amb, refl), ambient = amb.
IR = [(500, 100), (600, 0), (1000, 900), (50, 200), (4095, 4095), (0, 0), (300, 10), (2000, 1000)]
IR_CAL = [(1000, 100)] * 8
IR_AFTER = [(1000, 150), (1000, 50), (1000, 100), (1000, 1000), (1000, 0), (1000, 101), (1000, 99),
            (1000, 400)]


def prox(ir):
    return [min(a, r) for a, r in ir]


def amb(ir):
    return [a for a, _ in ir]


def irlist(ir):
    return [v for p in ir for v in p]


lines = []


def fmt_bytes(data):
    toks, i = [], 0
    while i < len(data):
        j = i
        while j < len(data) and data[j] == data[i]:
            j += 1
        if j - i >= 4:
            toks.append(f"{data[i]:02x}*{j - i}")
        else:
            toks += [f"{data[i]:02x}"] * (j - i)
        i = j
    return " ".join(toks)


def fmt_val(v):
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return ",".join(str(int(x)) for x in v) if len(v) > 1 else str(int(v[0]))
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


names = set()


def vec(name, msg, data, **fields):
    assert name not in names, name
    names.add(name)
    f = " ".join(f"{k}={fmt_val(v)}" for k, v in fields.items())
    lines.append(f"{name} | {msg} | {fmt_bytes(data)} | {f}".rstrip())


def comment(text):
    lines.append("")
    lines.append("# " + text)


def toks(s):
    out = b""
    while s:
        for t, b in TOK.items():
            if s.startswith(t):
                out += b
                s = s[len(t):]
                break
        else:
            raise ValueError(s)
    return out


def ascii_fields_reply(text_lines):
    f = {"lines": len(text_lines)}
    for i, t in enumerate(text_lines, 1):
        f[f"line{i}"] = t
    first = text_lines[0]
    letter = first.split(",", 1)[0]
    f["letter"] = letter
    if letter in NUMERIC:
        vals = [int(v) for v in first.split(",")[1:]]
        assert len(vals) == NUMERIC[letter], first
        f["values"] = vals
    return f


def ascii_args(text):
    """Decoded arguments per serial.md §3 (all well-formed in our vectors)."""
    parts = text.split(",")[1:]
    out = []
    for p in parts:
        v = int(p.strip())
        out.append(max(-32768, min(32767, v)))
    return out


def ascii(name, text, reply, term="cr", lead="", meta=None, reject=None, cmd=None):
    """One ASCII exchange: request `name`, reply `name`_r (list of lines, or None for none)."""
    meta = meta or {}
    data = toks(lead) + text.encode() + toks(term)
    if reject:
        f = {"reject": reject}
    else:
        c = text[0].upper()
        if c == "#":
            c = "#" + text[1].upper()
        f = {"text": text, "term": term}
        if lead:
            f["lead"] = lead
        f["cmd"] = cmd or c
        a = ascii_args(text)
        if a:
            f["args"] = a
    f.update(meta)
    vec(name, "serial.ascii.req", data, **f)
    if reply is None:
        vec(name + "_r", "serial.raw.reply", b"", x_req=name)
    else:
        data = b"".join(t.encode() + b"\r\n" for t in reply)
        vec(name + "_r", "serial.ascii.reply", data, **ascii_fields_reply(reply), x_req=name)


def i16(*v):
    return b"".join(struct.pack("<h", x) for x in v)


def bin_req(cmds, args, terminated=True):
    out = b""
    used = {k: list(v) for k, v in args.items()}
    for c in cmds:
        out += bytes([256 - ord(c)])
        if c in SETTER:
            n = SETTER[c]
            k = {"D": 2, "P": 2, "L": 2, "W": 3, "x": 1, "s": 2}[c]
            if c == "s" and used[c][1] & ST_PACE:
                k = 3                   # the budget byte follows (serial.md §9)
            a = used[c][:k]
            del used[c][:len(a)]
            if c in "DP":
                out += i16(*a)
            elif c == "x":
                out += struct.pack("<H", a[0])
            else:
                out += bytes(a)
            assert len(out) >= n
    assert all(not v for v in used.values())
    return out + (b"\0" if terminated else b"")


def binary(name, cmds, args=None, reply=b"", rfields=None, meta=None, terminated=True):
    args = args or {}
    data = bin_req(cmds, args, terminated)
    f = {"cmds": ",".join(cmds)}
    for k, v in args.items():
        f["args_" + k.lower()] = v
    f["terminated"] = int(terminated)
    f.update(meta or {})
    vec(name, "serial.bin.req", data, **f)
    getters = [c for c in cmds if c not in SETTER]
    rf = {"cmds": ",".join(getters)}
    rf.update(rfields or {})
    vec(name + "_r", "serial.bin.reply", reply, **rf, x_req=name)


def f32(*v):
    return b"".join(struct.pack("<f", x) for x in v)


def image(mode, w, h, pix):
    return bytes([mode, w & 0xff, h & 0xff]) + pix


def ramp(n):
    return bytes(k & 0xff for k in range(n))


# ------------------------------------------------------------------ streaming (serial.md §9)
ST_SENSORS, ST_IMAGE, ST_INFO, ST_REPLY = 1, 2, 3, 4
ST_NAMES = {ST_SENSORS: "sensors", ST_IMAGE: "image", ST_INFO: "info", ST_REPLY: "reply"}
ST_PACE = 0x08                      # -'s' flags bit 3: a byte budget follows


def crc16_ccitt(data):
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor."""
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


assert crc16_ccitt(b"123456789") == 0x29B1


def packet(ptype, seq, payload):
    head = bytes([0xA0 | ptype, seq & 0xFF]) + struct.pack("<H", len(payload)) + payload
    return head + struct.pack("<H", crc16_ccitt(head))


def pack12(values):
    out = b""
    for a, b in zip(values[0::2], values[1::2]):
        a, b = min(a, 4095), min(b, 4095)
        out += bytes([a & 0xFF, (a >> 8) | ((b & 0xF) << 4), b >> 4])
    return out


def sensors_payload(prox_values=None, steps=None):
    return (pack12(prox_values) if prox_values is not None else b"") + \
        (i16(*steps) if steps is not None else b"")


def info_payload(rate, flags, mode, w, h, frame_bytes, orient=0, budget=None):
    """Version 1 (11 bytes), or version 2 with the byte budget in effect (12 bytes)."""
    ver = 1 if budget is None else 2
    out = bytes([ver, rate, flags, mode]) + struct.pack("<HHH", w, h, frame_bytes) + bytes([orient])
    return out if budget is None else out + bytes([budget])


def image_payload(offset, data):
    return struct.pack("<H", offset) + data


def pkt_fields(ptype, seq, payload):
    f = {"type": ST_NAMES[ptype], "seq": seq, "len": len(payload)}
    if ptype == ST_SENSORS:
        if len(payload) in (12, 16):
            v = payload[:12]
            f["prox"] = [v[3 * k] | (v[3 * k + 1] & 0xF) << 8 if j == 0 else
                         (v[3 * k + 1] >> 4) | v[3 * k + 2] << 4
                         for k in range(4) for j in (0, 1)]
        if len(payload) in (4, 16):
            f["steps"] = list(struct.unpack("<hh", payload[-4:]))
    elif ptype == ST_INFO:
        ver, rate, flags, mode = payload[:4]
        w, h, fb = struct.unpack("<HHH", payload[4:10])
        f.update(version=ver, rate=rate, flags=flags, mode=mode, width=w, height=h,
                 frame_bytes=fb, orientation=payload[10])
        if len(payload) == 12:
            f["budget"] = payload[11]
    elif ptype == ST_IMAGE:
        f.update(offset=struct.unpack("<H", payload[:2])[0], data_len=len(payload) - 2,
                 byte0=payload[2])
    else:
        f["data_len"] = len(payload)
        if payload.endswith(b"\r\n"):
            f["line1"] = payload.split(b"\r\n", 1)[0].decode("latin-1")
    return f


def stream_pkt(name, ptype, seq, payload, **extra):
    vec(name, "serial.stream.pkt", packet(ptype, seq, payload), **pkt_fields(ptype, seq, payload),
        **extra)


def stream_seq(name, packets, x_req):
    """A reply made of whole packets: types and seqs listed, bytes = the packets in order."""
    data = b"".join(packet(*p) for p in packets)
    vec(name, "serial.stream", data, packets=len(packets),
        types=",".join(ST_NAMES[p[0]] for p in packets), seqs=[p[1] for p in packets],
        x_req=x_req)


def camera_stream_bytes(ticks, frame, rate, flags, mode, w, h, budget=None):
    """What a camera-only stream sends in `ticks` ticks after the one that parsed the start:
    the wire's byte rate (1.152 bytes per 100 us tick), or the budget's (budget x 100 B/s:
    budget x 10 thousandths of a byte per tick), remainder carried, over the packets info, then
    frame after frame, each one chunk (frames here are below 1024 bytes)."""
    fb = len(frame)
    out = packet(ST_INFO, 0, info_payload(rate, flags, mode, w, h, fb, budget=budget))
    seq, k = 1, 0
    need = (ticks - 1) * (budget * 10 if budget else 1152) // 1000
    while len(out) < need:
        out += packet(ST_IMAGE, seq, image_payload(0, frame))
        seq, k = seq + 1, k + 1
    return out[:need]


def stream_vectors(n_ir):
    comment("Streaming extension (serial.md §9): -'s' rate flags; packets [0xA0|type][seq][len]"
            "[payload][crc]")
    p = prox(IR)
    binary("stream_start_sensors", ["s"], {"s": [20, 3]}, meta={**n_ir, "x_wait_ms": 120})
    lines.pop()                     # the reply is a stream, not a binary reply
    names.discard("stream_start_sensors_r")
    sp = sensors_payload(p, [0, 0])
    stream_seq("stream_start_sensors_r",
               [(ST_INFO, 0, info_payload(20, 3, 1, 40, 40, 0)), (ST_SENSORS, 1, sp),
                (ST_SENSORS, 2, sp), (ST_SENSORS, 3, sp)], "stream_start_sensors")
    binary("stream_stop", ["s"], {"s": [0, 0]}, meta={"x_setup": "stream_start_sensors"})
    lines.pop()
    names.discard("stream_stop_r")
    stream_seq("stream_stop_r", [(ST_INFO, 4, info_payload(0, 3, 1, 40, 40, 0))], "stream_stop")
    ascii("stream_framed_reply", "#W,500", None, meta={"x_setup": "stream_start_sensors"})
    lines.pop()
    names.discard("stream_framed_reply_r")
    stream_seq("stream_framed_reply_r", [(ST_REPLY, 4, b"#w,500,0\r\n")], "stream_framed_reply")
    ascii("stream_v_after_stop", "V", VERSION, meta={"x_setup": "stream_start_sensors,stream_stop"})
    binary("stream_stop_idle", ["s"], {"s": [0, 0]})           # not streaming: no effect
    binary("stream_start_camera", ["s"], {"s": [30, 4]},
           meta={"x_setup": "ascii_j_tiny_grey", "x_cam": "ramp", "x_wait_ms": 30})
    lines.pop()
    names.discard("stream_start_camera_r")
    frame = image(0, 16, 8, ramp(128))
    vec("stream_start_camera_r", "serial.raw.reply",
        camera_stream_bytes(300, frame, 30, 4, 0, 16, 8), x_req="stream_start_camera")

    comment("Streaming with a byte budget: -'s' rate flags|8 budget (100 B/s units), info version 2")
    binary("stream_start_paced", ["s"], {"s": [20, 3 | ST_PACE, 80]}, meta={**n_ir, "x_wait_ms": 120})
    lines.pop()
    names.discard("stream_start_paced_r")
    stream_seq("stream_start_paced_r",
               [(ST_INFO, 0, info_payload(20, 3, 1, 40, 40, 0, budget=80)), (ST_SENSORS, 1, sp),
                (ST_SENSORS, 2, sp), (ST_SENSORS, 3, sp)], "stream_start_paced")
    binary("stream_start_paced_wire", ["s"], {"s": [20, 3 | ST_PACE, 0]}, meta={"x_wait_ms": 10})
    lines.pop()
    names.discard("stream_start_paced_wire_r")
    stream_seq("stream_start_paced_wire_r",
               [(ST_INFO, 0, info_payload(20, 3, 1, 40, 40, 0, budget=0)),
                (ST_SENSORS, 1, sensors_payload([0] * 8, [0, 0]))], "stream_start_paced_wire")
    binary("stream_start_camera_paced", ["s"], {"s": [30, 4 | ST_PACE, 40]},
           meta={"x_setup": "ascii_j_tiny_grey", "x_cam": "ramp", "x_wait_ms": 30})
    lines.pop()
    names.discard("stream_start_camera_paced_r")
    vec("stream_start_camera_paced_r", "serial.raw.reply",
        camera_stream_bytes(300, frame, 30, 4, 0, 16, 8, budget=40), x_req="stream_start_camera_paced")
    stream_pkt("pkt_info_paced", ST_INFO, 0, info_payload(20, 7, 1, 40, 40, 3203, budget=78))
    stream_pkt("pkt_info_paced_wire", ST_INFO, 5, info_payload(0, 7, 1, 40, 40, 0, budget=0))
    vec("pkt_bad_info_len_13", "serial.stream.pkt", packet(ST_INFO, 0, b"\2" * 13), reject="bad_size")

    comment("Streaming packets one by one (codecs decode and re-encode; no firmware exchange)")
    stream_pkt("pkt_sensors", ST_SENSORS, 7, sensors_payload(p, [-5, 1234]))
    stream_pkt("pkt_sensors_max", ST_SENSORS, 255, sensors_payload([4095, 0] * 4, [32767, -32768]))
    stream_pkt("pkt_sensors_prox_only", ST_SENSORS, 0, sensors_payload(p))
    stream_pkt("pkt_sensors_steps_only", ST_SENSORS, 1, sensors_payload(None, [100, -100]))
    stream_pkt("pkt_info_start", ST_INFO, 0, info_payload(20, 7, 1, 40, 40, 3203))
    stream_pkt("pkt_info_rotated", ST_INFO, 0, info_payload(50, 7, 0, 40, 40, 1603, 1))
    stream_pkt("pkt_info_stopped", ST_INFO, 42, info_payload(0, 7, 1, 40, 40, 0))
    stream_pkt("pkt_image_first", ST_IMAGE, 3, image_payload(0, image(1, 40, 40, b"") +
                                                             bytes([0xf8, 0x1f] * 270)))
    stream_pkt("pkt_image_mid", ST_IMAGE, 9, image_payload(3203 - 545, bytes(range(256)) * 2 +
                                                            bytes(33)))
    stream_pkt("pkt_image_last_byte", ST_IMAGE, 10, image_payload(3202, b"\x55"))
    stream_pkt("pkt_reply", ST_REPLY, 77, b"#w,500,0\r\n")
    good = packet(ST_SENSORS, 7, sensors_payload(p, [-5, 1234]))
    vec("pkt_bad_crc", "serial.stream.pkt", good[:-1] + bytes([good[-1] ^ 1]), reject="bad_crc")
    vec("pkt_bad_sync", "serial.stream.pkt", bytes([0xB1]) + good[1:], reject="bad_header")
    vec("pkt_bad_type", "serial.stream.pkt", packet(9, 0, b"ab"), reject="bad_header")
    vec("pkt_bad_sensor_len", "serial.stream.pkt", packet(ST_SENSORS, 0, b"\0" * 10),
        reject="bad_size")
    vec("pkt_bad_info_len", "serial.stream.pkt", packet(ST_INFO, 0, b"\1" * 10), reject="bad_size")
    vec("pkt_image_too_long", "serial.stream.pkt",
        packet(ST_IMAGE, 0, image_payload(0, b"\0" * 1025)), reject="bad_size")
    vec("pkt_truncated", "serial.stream.pkt", good[:-3], reject="truncated")
    vec("pkt_surplus", "serial.stream.pkt", good + b"\0", reject="bad_size")


def main():
    acc = [2048, 2049, 2848]
    comment("ASCII mode: every command")
    ascii("ascii_a", "A", [f"a,{acc[0]},{acc[1]},{acc[2]}"], meta={"x_acc": acc})
    ascii("ascii_b_on", "B,1", ["b"])
    ascii("ascii_b_toggle", "B,2", ["b"])
    ascii("ascii_c", "C", ["c,11"], meta={"x_sel": 11})
    ascii("ascii_d_neg", "D,-200,1500", ["d"])
    ascii("ascii_e_after_d", "E", ["e,-200,1500"], meta={"x_setup": "ascii_d_neg"})
    ascii("ascii_e_boot", "E", ["e,0,0"])
    ascii("ascii_f", "F,2", ["f"])
    ascii("ascii_h", "H", HELP)
    ascii("ascii_i_default", "I", ["i,1,40,40,8,3200"])
    ascii("ascii_j_grey", "J,0,80,40,4", ["j"])
    ascii("ascii_i_grey", "I", ["i,0,80,40,4,3200"], meta={"x_setup": "ascii_j_grey"})
    ascii("ascii_j_origin", "J,1,32,24,2,100,50", ["j"])
    ascii("ascii_i_origin", "I", ["i,1,32,24,2,1536"], meta={"x_setup": "ascii_j_origin"})
    ascii("ascii_j_webots", "J,1,40,30,4,-1,-1", ["j"], term="lf")
    ascii("ascii_i_webots", "I", ["i,1,40,30,4,2400"], meta={"x_setup": "ascii_j_webots"})
    ascii("ascii_j_too_big", "J,1,60,40,1", ["j"])
    ascii("ascii_i_too_big", "I", ["i,1,40,40,8,3200"],
          meta={"x_setup": "ascii_j_grey,ascii_j_too_big"})
    ascii("ascii_j_limit", "J,1,48,36,8", ["j"])
    ascii("ascii_i_limit", "I", ["i,1,48,36,8,3456"], meta={"x_setup": "ascii_j_limit"})
    ascii("ascii_j_bad_zoom", "J,0,40,40,3", ["j"])
    ascii("ascii_i_bad_zoom", "I", ["i,1,40,40,8,3200"],
          meta={"x_setup": "ascii_j_grey,ascii_j_bad_zoom"})
    ascii("ascii_j_outside", "J,0,40,40,8,400,0", ["j"])
    ascii("ascii_i_outside", "I", ["i,1,40,40,8,3200"],
          meta={"x_setup": "ascii_j_grey,ascii_j_outside"})
    ascii("ascii_k", "K", K_LINES, meta={"x_ir": irlist(IR_CAL), "x_wait_ms": 1500})
    ascii("ascii_l_one", "L,3,1", ["l"])
    ascii("ascii_l_all", "L,9,1", ["l"])
    ascii("ascii_m", "M", ["m,0,0,0"])
    ascii("ascii_n", "N", ["n," + ",".join(map(str, prox(IR)))], meta={"x_ir": irlist(IR)})
    cal = [max(0, p - 100) for p in prox(IR_AFTER)]
    ascii("ascii_n_calibrated", "N", ["n," + ",".join(map(str, cal))],
          meta={"x_ir": irlist(IR_CAL), "x_setup": "ascii_k", "x_ir2": irlist(IR_AFTER),
                "x_run_ms": 100})
    ascii("ascii_o", "O", ["o," + ",".join(map(str, amb(IR)))], meta={"x_ir": irlist(IR)})
    ascii("ascii_p_wrap", "P,32767,-32768", ["p"])
    ascii("ascii_q_wrap", "Q", ["q,32767,-32768"], meta={"x_setup": "ascii_p_wrap"})
    ascii("ascii_d_400", "D,400,-400", ["d"])
    ascii("ascii_q_motion_wrap", "Q", ["q,-32759,32758"],
          meta={"x_setup": "ascii_p_wrap,ascii_d_400", "x_run_ms": 6})
    ascii("ascii_r", "R", ["r"])
    ascii("ascii_s", "S", ["s"])
    ascii("ascii_e_after_s", "E", ["e,0,0"], meta={"x_setup": "ascii_d_neg,ascii_s"})
    ascii("ascii_t", "T,3", ["t"])
    ascii("ascii_u", "U", ["u,0,0,0"])
    ascii("ascii_v", "V", VERSION)

    comment("ASCII mode: extensions (command watchdog, error counters)")
    ascii("ascii_wd_read", "#W", ["#w,0,0"])
    ascii("ascii_wd_set", "#W,500", ["#w,500,0"])
    ascii("ascii_wd_2000", "#W,2000", ["#w,2000,0"])
    ascii("ascii_wd_off", "#w,0", ["#w,0,0"])
    ascii("ascii_wd_trip", "#W", ["#w,2000,1"],
          meta={"x_setup": "ascii_wd_2000,ascii_d_neg", "x_run_ms": 2100})
    ascii("ascii_e_after_trip", "E", ["e,0,0"],
          meta={"x_setup": "ascii_wd_2000,ascii_d_neg", "x_run_ms": 2100})
    ascii("ascii_e_stock_keeps_driving", "E", ["e,-200,1500"],
          meta={"x_setup": "ascii_d_neg", "x_run_ms": 5000})
    ascii("ascii_wd_off_no_trip", "#W", ["#w,0,0"],
          meta={"x_setup": "ascii_wd_off,ascii_d_neg", "x_run_ms": 2500})
    ascii("ascii_e_poll", "E", ["e,0,0"], meta={"x_wait_ms": 400})
    ascii("ascii_wd_poll_no_trip", "#W", ["#w,500,0"],
          meta={"x_setup": "ascii_wd_set,ascii_d_neg" + ",ascii_e_poll" * 10})
    ascii("ascii_err_boot", "#E", ["#e,0,0,0,0"])
    ascii("ascii_err_counted", "#E", ["#e,0,1,2,0"],
          meta={"x_setup": "ascii_too_long,ascii_unknown,bin_unknown_code"})

    comment("ASCII mode: edge cases")
    ascii("ascii_lower_lf", "d,100,100", ["d"], term="lf")
    ascii("ascii_crlf", "Q", ["q,0,0"], term="crlf")
    ascii("ascii_leading_crlf", "C", ["c,0"], lead="crlfcrlf")
    ascii("ascii_webots_nul", "V", VERSION, term="lfnul")
    ascii("ascii_spaces", "D, 50 , -50", ["d"])
    ascii("ascii_e_spaces", "E", ["e,50,-50"], meta={"x_setup": "ascii_spaces"})
    ascii("ascii_plus", "D,+100,100", ["d"])
    ascii("ascii_missing_arg", "D,300", ["d"])
    ascii("ascii_e_missing", "E", ["e,300,0"], meta={"x_setup": "ascii_missing_arg"})
    ascii("ascii_saturate", "D,40000,-40000", ["d"])
    ascii("ascii_e_saturate", "E", ["e,32767,-32768"], meta={"x_setup": "ascii_saturate"})
    ascii("ascii_max_line", "T," + "0" * 61, ["t"])
    ascii("ascii_too_long", "N" + "1" * 63, ["z,Line too long"], reject="too_long")
    ascii("ascii_unknown", "G", ["z,Command not found"], reject="bad_command")
    ascii("ascii_unknown_x", "X,5", ["z,Command not found"], reject="bad_command")
    ascii("ascii_unknown_sharp", "#Q", ["z,Command not found"], reject="bad_command")
    ascii("ascii_no_term", "V", None, term="", reject="no_terminator")
    ascii("ascii_recover_after_long", "C", ["c,0"], meta={"x_setup": "ascii_too_long"})

    n_ir = {"x_ir": irlist(IR)}
    comment("Binary mode: every command")
    binary("bin_a", ["a"], reply=i16(*acc), rfields={"acc": acc}, meta={"x_acc": acc})
    binary("bin_acc_sph", ["A"], reply=f32(800.0, 180.0, 90.0),
           rfields={"acceleration": 800.0, "orientation": 180.0, "inclination": 90.0},
           meta={"x_acc": [2048, 2848, 2048]})
    binary("bin_acc_sph_zero", ["A"], reply=f32(0.0, 0.0, 0.0),
           rfields={"acceleration": 0.0, "orientation": 0.0, "inclination": 0.0},
           meta={"x_acc": [2048, 2048, 2048]})
    binary("bin_d_neg", ["D"], {"D": [-200, 1500]})
    binary("bin_e", ["E"], reply=i16(-200, 1500), rfields={"speeds": [-200, 1500]},
           meta={"x_setup": "bin_d_neg"})
    binary("bin_d_zero_args", ["D"], {"D": [0, 0]})
    binary("bin_i_rgb", ["I"], reply=image(1, 40, 40, b"\xf8" * 3200),
           rfields={"mode": 1, "width": 40, "height": 40, "size": 3200, "pixel0": 0xf8f8},
           meta={"x_cam": "fill:f8"})
    binary("bin_i_grey_default_cam", ["I"], reply=image(0, 40, 40, b"\x80" * 1600),
           rfields={"mode": 0, "width": 40, "height": 40, "size": 1600, "pixel0": 0x80},
           meta={"x_setup": "ascii_j_grey40"})
    binary("bin_i_rgb_ramp", ["I"], reply=image(1, 4, 2, ramp(16)),
           rfields={"mode": 1, "width": 4, "height": 2, "size": 16, "pixel0": 0x0001,
                    "pixel1": 0x0203},
           meta={"x_setup": "ascii_j_tiny_rgb", "x_cam": "ramp"})
    binary("bin_i_grey_ramp", ["I"], reply=image(0, 16, 8, ramp(128)),
           rfields={"mode": 0, "width": 16, "height": 8, "size": 128, "pixel0": 0, "pixel1": 1},
           meta={"x_setup": "ascii_j_tiny_grey", "x_cam": "ramp"})
    binary("bin_l_body", ["L"], {"L": [8, 1]})
    binary("bin_l_ring", ["L"], {"L": [3, 2]})
    binary("bin_m", ["M"], reply=i16(0, 0, 0), rfields={"floor": [0, 0, 0]})
    binary("bin_n", ["N"], reply=i16(*prox(IR)), rfields={"prox": prox(IR)}, meta=n_ir)
    binary("bin_o", ["O"], reply=i16(*amb(IR)), rfields={"ambient": amb(IR)}, meta=n_ir)
    binary("bin_p_wrap", ["P"], {"P": [32767, -32768]})
    binary("bin_q_wrap", ["Q"], reply=i16(32767, -32768), rfields={"steps": [32767, -32768]},
           meta={"x_setup": "bin_p_wrap"})
    binary("bin_d_400", ["D"], {"D": [400, -400]})
    binary("bin_q_motion_wrap", ["Q"], reply=i16(-32759, 32758),
           rfields={"steps": [-32759, 32758]},
           meta={"x_setup": "bin_p_wrap,bin_d_400", "x_run_ms": 6})
    binary("bin_u", ["u"], reply=i16(0, 0, 0), rfields={"mic": [0, 0, 0]})
    binary("bin_w_consumed", ["W", "Q"], {"W": [0, 0, 0]}, reply=i16(0, 0),
           rfields={"steps": [0, 0]})

    comment("Binary mode: extensions (-'x' set watchdog, -'y' read it)")
    binary("bin_wd_set", ["x"], {"x": [500]})
    binary("bin_wd_read_boot", ["y"], reply=struct.pack("<HI", 0, 0),
           rfields={"watchdog": [0, 0]})
    binary("bin_wd_read_set", ["y"], reply=struct.pack("<HI", 500, 0),
           rfields={"watchdog": [500, 0]}, meta={"x_setup": "bin_wd_set"})
    binary("bin_wd_trip", ["y", "E"], reply=struct.pack("<HI", 500, 1) + i16(0, 0),
           rfields={"watchdog": [500, 1], "speeds": [0, 0]},
           meta={"x_setup": "bin_wd_set,bin_d_neg", "x_run_ms": 600})

    comment("Binary mode: chained batches, the stock quirks, malformed input")
    binary("bin_chain", ["D", "N", "Q"], {"D": [100, -100]},
           reply=i16(*prox(IR)) + i16(0, 0), rfields={"prox": prox(IR), "steps": [0, 0]},
           meta=n_ir)
    binary("bin_chain_monitor", ["N", "A"], reply=i16(*prox(IR)) + f32(0.0, 0.0, 0.0),
           rfields={"prox": prox(IR), "acceleration": 0.0},
           meta={**n_ir, "x_acc": [2048, 2048, 2048]})
    binary("bin_chain_roscpp", ["a", "E", "M", "N", "Q", "u"],
           reply=i16(*acc) + i16(0, 0) + i16(0, 0, 0) + i16(*prox(IR)) + i16(0, 0) + i16(0, 0, 0),
           rfields={"acc": acc, "speeds": [0, 0], "floor": [0, 0, 0], "prox": prox(IR),
                    "steps": [0, 0], "mic": [0, 0, 0]},
           meta={**n_ir, "x_acc": acc})
    binary("bin_chain_webots", ["D", "L", "L", "a", "M", "N", "O", "Q", "I"],
           {"D": [50, 60], "L": [0, 1, 9, 1]},
           reply=i16(*acc) + i16(0, 0, 0) + i16(*prox(IR)) + i16(*amb(IR)) + i16(0, 0) +
           image(1, 40, 40, b"\x1f" * 3200),
           rfields={"acc": acc, "prox": prox(IR), "ambient": amb(IR), "mode": 1,
                    "width": 40, "height": 40, "size": 3200, "pixel0": 0x1f1f},
           meta={**n_ir, "x_acc": acc, "x_cam": "fill:1f"})
    binary("bin_chain_leds", ["L"] * 10, {"L": [i for k in range(10) for i in (k, 1)]})
    binary("bin_l_no_term", ["L"], {"L": [3, 1]}, terminated=False)
    binary("bin_rospy_close", ["N"], reply=i16(*prox(IR)), rfields={"prox": prox(IR)},
           meta={**n_ir, "x_setup": "bin_l_no_term"})
    ascii("ascii_swallowed_in_binary", "V", None, meta={"x_setup": "bin_l_no_term"})
    vec("bin_unknown_code", "serial.bin.req", bytes([0xe0, 0xb2, 0]), reject="bad_command",
        **n_ir)
    vec("bin_unknown_code_r", "serial.bin.reply", i16(*prox(IR)), cmds="N", prox=prox(IR),
        x_req="bin_unknown_code")
    vec("bin_positive_skipped", "serial.bin.req", bytes([0xb2, 0x41, 0x0d, 0xaf, 0]),
        reject="bad_command", **n_ir)
    vec("bin_positive_skipped_r", "serial.bin.reply", i16(*prox(IR)) + i16(0, 0), cmds="N,Q",
        prox=prox(IR), steps=[0, 0], x_req="bin_positive_skipped")
    vec("bin_truncated", "serial.bin.req", bytes([0xbc, 0x64]), reject="truncated")
    vec("bin_truncated_r", "serial.raw.reply", b"", x_req="bin_truncated")
    vec("raw_resync", "serial.raw.req", b"\0" * 5 + b"\r", x_setup="bin_truncated")
    vec("raw_resync_r", "serial.raw.reply", b"", x_req="raw_resync")
    vec("raw_resync_then_c", "serial.raw.req", b"\0" * 5 + b"\rC\r", x_setup="bin_truncated")
    vec("raw_resync_then_c_r", "serial.raw.reply", b"c,0\r\n", x_req="raw_resync_then_c")
    vec("raw_garbage", "serial.raw.req", bytes([0x13, 0x37, 0xfe, 0x00, 0x7f, 0x0d, 0x51, 0x0d]))
    vec("raw_garbage_r", "serial.raw.reply", b"z,Command not found\r\nq,0,0\r\n",
        x_req="raw_garbage")
    vec("raw_idle_nul_cr", "serial.raw.req", b"\0\0\r\n\r\0C\n")
    vec("raw_idle_nul_cr_r", "serial.raw.reply", b"c,0\r\n", x_req="raw_idle_nul_cr")
    # Set-up lines used above.
    ascii("ascii_j_grey40", "J,0,40,40,8", ["j"])
    ascii("ascii_j_tiny_rgb", "J,1,4,2,8", ["j"])
    ascii("ascii_j_tiny_grey", "J,0,16,8,4", ["j"])

    stream_vectors(n_ir)

    comment("Malformed replies (codecs must reject them; no firmware exchange)")
    vec("bad_bin_reply_short", "serial.bin.reply", b"\0" * 15, cmds="N", reject="bad_size")
    vec("bad_bin_reply_long", "serial.bin.reply", b"\0" * 5, cmds="Q", reject="bad_size")
    vec("bad_bin_reply_image_short", "serial.bin.reply", image(1, 40, 40, b"\xf8" * 3199),
        cmds="I", reject="bad_size")
    vec("bad_bin_reply_empty", "serial.bin.reply", b"", cmds="E", reject="bad_size")
    vec("bad_ascii_reply_no_crlf", "serial.ascii.reply", b"d", reject="bad_format")
    vec("bad_ascii_reply_value", "serial.ascii.reply", b"q,12x,3\r\n", reject="bad_format")
    vec("bad_ascii_reply_count", "serial.ascii.reply", b"n,1,2,3\r\n", reject="bad_format")
    vec("bad_ascii_reply_empty", "serial.ascii.reply", b"", reject="bad_format")

    OUT.write_text(HEADER + "\n".join(lines) + "\n")
    print(f"wrote {len(names)} vectors to {OUT}", file=sys.stderr)


HEADER = """\
# Golden vectors of the e-puck serial protocol (protocol/serial.md), both modes.
# Generated by firmware/epuck_dspic/tools/gen_serial_vectors.py (change it, rerun it).
#
# Message types and their fields:
#   serial.ascii.req    one ASCII request: text="D,100,-100" (line content as sent), term (the
#                       terminator as tokens cr/lf/nul, e.g. "crlf"; "" = none), lead (tokens
#                       sent before the line, absent = none), cmd="D" (decoded command: first
#                       byte upper-cased; "#W"/"#E" for the extensions), args=100,-100 (decoded
#                       integer arguments, absent when none). Encoding = lead + text + term.
#   serial.ascii.reply  one reply: lines=N, line1..lineN (each line's content, every line ends
#                       \\r\\n on the wire), letter (line1 up to its first comma), values (the
#                       integers of line1 for the numeric replies a c e i m n o q u #w #e,
#                       which have 3 1 2 5 3 8 8 2 3 2 4 values).
#   serial.bin.req      one binary batch: cmds="D,N,Q" (command letters in order; byte = 256 -
#                       letter), args_d, args_l, args_p, args_w, args_x (the arguments of all
#                       -'D' / -'L' / -'P' / -'W' / -'x' of the batch, concatenated in order:
#                       D,P 2 x i16; L 2 x u8; W 3 x u8; x 1 x u16), terminated=1 (0: no 0x00).
#   serial.bin.reply    the reply to a batch: cmds="N,Q" (the getters of the batch, in order;
#                       reply bytes a 6, A 12, E 4, I 3+size, M 6, N 16, O 16, Q 4, u 6, y 6)
#                       and the decoded values: acc (a), acceleration orientation inclination
#                       (A, f32), speeds (E), mode width height size pixel0 pixel1 (I; pixels
#                       as big-endian u16 in RGB565, u8 in grey), floor (M), prox (N),
#                       ambient (O), steps (Q), mic (u), watchdog=timeout_ms,trips (y).
#   serial.raw.req/.reply  bytes with no decoded fields (garbage, resync); codecs skip them.
#   serial.stream.pkt   one streaming packet (serial.md §9): type (sensors image info reply),
#                       seq, len (payload bytes) and by type: prox (8 x 12-bit), steps (i16 x2);
#                       version rate flags mode width height frame_bytes orientation, and
#                       budget when version 2 (info);
#                       offset data_len byte0 (image: data_len bytes of the frame from
#                       offset, byte0 the first); data_len and, for a text reply, line1
#                       (its first line without CR LF) (reply).
#   serial.stream       whole packets back to back: packets=N, types, seqs (each packet must
#                       decode; the concatenation of their encodings is the bytes).
#   -'s' (streaming start/stop) is a binary setter: args_s = rate, flags (2 x u8), and the
#                       byte budget (u8, 100 B/s) when flags has bit 3 (0x08).
# reject=<reason>: the codec must refuse the bytes: bad_command (unknown command letter or
#   code), truncated (bytes end inside arguments or a packet), too_long (line over 63 bytes),
#   no_terminator, bad_size (reply length does not match cmds; packet length wrong for its
#   type or bytes after it), bad_format (bad reply text), bad_header (packet sync nibble or
#   type), bad_crc (packet checksum).
#
# Keys starting with x_ drive the firmware test (firmware/epuck_dspic/tests) and are not
# decoded by codecs. Each request is one exchange on a freshly booted robot (banner drained):
#   1. apply x_sel (selector), x_acc (raw x,y,z; default 2048,2048,2848), x_ir (ambient,
#      reflected for sensors 0..7; default all 0), x_cam ("fill:hh" every pixel byte hh,
#      "ramp" byte k = k mod 256; default the host port's mid-grey pattern), run 100 ms;
#   2. for each name in x_setup: send that request, run its x_wait_ms (default 20 ms), drop
#      the output;
#   3. apply x_ir2 if given, run x_run_ms (default 0);
#   4. send this request, run x_wait_ms (default 20 ms); all output must equal the bytes of
#      the reply vector whose x_req names this request (one per request).
"""

if __name__ == "__main__":
    main()
