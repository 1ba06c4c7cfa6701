#!/usr/bin/env python3
"""The host's end of the I/O board link against the firmware running under QEMU.

Runs `qemu-system-arm -machine netduinoplus2` (STM32F405) on the firmware built with the `qemu`
feature, with USART1 on a loopback TCP socket that this script listens on. It plays the host of
docs/io-board.md: it waits for the firmware's ready byte, answers each sample frame with one
command frame (150 rpm, forward) for the first COMMANDS samples, slips in one duplicated command
(stale, F1), one command with a flipped bit (CRC error) and one frame that is not a command, then
goes silent; like the station it sends one command per look at the link, however many samples
queued up. The firmware exits through semihosting after its fixed number of ticks (5,000:
10 s of virtual time, ample for the 43 round trips even on a loaded machine).

Its decoder is written from docs/io-board.md alone (COBS, CRC-32/ISO-HDLC = zlib.crc32, the
field table), independently of the Rust codec. It checks, and exits 1 on any miss:
- every frame from the board decodes (COBS, length 48, magic, version, CRC);
- the sample sequence advances by one from frame to frame;
- every sample has the board-fault bit (QEMU has no ADS131M06 on SPI1: every read fails);
- after the host went silent the watchdog bit (17) is set, to the end of the run;
- the firmware's summary: every valid command taken, exactly one stale, one CRC error and one
  dropped frame, no frame lost to a full queue, the motor's command deadline never tripped
  (a tick every period), the period measured on SysTick (168 MHz core clock) within 1.9–2.2 ms,
  the motor on for at least one tick and off at the end, exit status 0.

QEMU runs with `-icount shift=0,sleep=off`: virtual time comes from the instruction count alone
(1 ns per instruction) and skips ahead while the firmware idles, so the 5,000 ticks (10 s of
virtual time) take a second or two and the tick period does not depend on the host's load
(with `sleep=on` virtual time follows real time while idle, and QEMU coalesces timer periods).
The host's replies still take real time, so a command lands 0 to a few ticks after its sample;
nothing below depends on that. The QEMU run and every socket
wait are bounded (TIMEOUT_S).
"""

import re
import socket
import struct
import subprocess
import sys
import zlib

COMMANDS = 40
TIMEOUT_S = 60


def cobs_encode(data: bytes) -> bytes:
    out = bytearray()
    block = bytearray()
    for b in data:
        if b == 0:
            out.append(len(block) + 1)
            out += block
            block = bytearray()
        else:
            block.append(b)
    out.append(len(block) + 1)
    out += block
    out.append(0)
    return bytes(out)


def cobs_decode(frame: bytes) -> bytes:
    out = bytearray()
    i = 0
    while i < len(frame):
        code = frame[i]
        if code == 0 or i + code > len(frame):
            raise ValueError(f"COBS code {code} at {i} in {frame.hex()}")
        out += frame[i + 1 : i + code]
        i += code
        if i < len(frame):
            out.append(0)
    return bytes(out)


def command(seq: int, rpm: int = 150, flags: int = 1) -> bytes:
    body = b"HC" + bytes([1, flags]) + struct.pack("<II", seq, rpm)
    return body + struct.pack("<I", zlib.crc32(body))


def decode_sample(d: bytes) -> dict:
    if len(d) != 48:
        raise ValueError(f"sample of {len(d)} bytes")
    if d[0:2] != b"PS" or d[2] != 1:
        raise ValueError(f"magic/version {d[0:3]!r}")
    (crc,) = struct.unpack("<I", d[44:48])
    if zlib.crc32(d[:44]) != crc:
        raise ValueError("CRC")
    seq, time_us = struct.unpack("<IQ", d[4:16])
    lengths = struct.unpack("<6i", d[16:40])
    (status,) = struct.unpack("<I", d[40:44])
    return {"seq": seq, "time_us": time_us, "lengths": lengths, "status": status}


def main() -> int:
    if len(sys.argv) != 2:
        print("usage: host_link.py FIRMWARE_ELF", file=sys.stderr)
        return 2
    elf = sys.argv[1]
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    server.settimeout(TIMEOUT_S)
    port = server.getsockname()[1]
    qemu = subprocess.Popen(
        [
            "qemu-system-arm",
            "-machine", "netduinoplus2",
            "-display", "none",
            "-monitor", "none",
            "-semihosting-config", "enable=on,target=native",
            "-icount", "shift=0,sleep=off",
            "-chardev", f"socket,id=link,host=127.0.0.1,port={port},server=off",
            "-serial", "chardev:link",
            "-kernel", elf,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    conn, _ = server.accept()
    conn.settimeout(TIMEOUT_S)
    failures = []
    samples = []
    buf = bytearray()
    ready = False
    sent = 0
    silent_from = None  # index in `samples` of the first sample after the last command
    extras = [
        command(COMMANDS - 1),  # a duplicate of the last command: stale
        # the next command with a bit of its speed flipped: a CRC error
        command(COMMANDS)[:8] + bytes([command(COMMANDS)[8] ^ 0x01]) + command(COMMANDS)[9:],
        b"\x01\x02\x03",  # not a command's length
    ]
    while True:
        try:
            chunk = conn.recv(4096)
        except socket.timeout:
            failures.append("timed out waiting for the board")
            break
        if not chunk:
            break
        buf += chunk
        fresh = 0
        while 0 in buf:
            end = buf.index(0)
            frame, buf = bytes(buf[:end]), buf[end + 1 :]
            if not frame:
                ready = True
                fresh += 1
                continue
            try:
                samples.append(decode_sample(cobs_decode(frame)))
                fresh += 1
            except ValueError as e:
                failures.append(f"board frame refused: {e}")
        # Like the station, one command per look at the link however many samples queued up
        # (it uses the newest): a host that fell behind does not send a burst.
        if not fresh:
            continue
        if sent < COMMANDS:
            conn.sendall(cobs_encode(command(sent)))
            sent += 1
        elif extras:
            conn.sendall(cobs_encode(extras.pop(0)))
        elif silent_from is None:
            silent_from = len(samples)
    try:
        out, _ = qemu.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        qemu.kill()
        out, _ = qemu.communicate()
        failures.append("QEMU did not exit")
    text = out.decode(errors="replace")
    print(text, end="")
    if not ready:
        failures.append("no ready byte from the board")
    if not samples:
        failures.append("no sample from the board")
    for a, b in zip(samples, samples[1:]):
        if b["seq"] != (a["seq"] + 1) % 2**32:
            failures.append(f"sample sequence {a['seq']} -> {b['seq']}")
            break
    if any(not s["status"] & (1 << 16) for s in samples):
        failures.append("a sample without the board-fault bit (QEMU has no ADC)")
    if silent_from is None or silent_from >= len(samples):
        failures.append("the run ended before the host went silent")
    else:
        # Commands still in flight when the host went silent may land a few periods later, so
        # the bit is required in the second half of the silence (hundreds of periods), and in
        # the last sample.
        tail = samples[silent_from:]
        if not tail or not tail[-1]["status"] & (1 << 17):
            failures.append("the watchdog bit is not set at the end of the silence")
        elif any(not s["status"] & (1 << 17) for s in tail[len(tail) // 2 :]):
            failures.append("the watchdog bit cleared in the silence")
    m = re.search(r"^endoctl-stm32f4: (.*)$", text, re.M)
    if not m:
        failures.append("no summary line")
    else:
        f = dict(kv.split("=", 1) for kv in m.group(1).split())
        expect = {
            "commands": str(COMMANDS),
            "stale_commands": "1",
            "crc_errors": "1",
            "frame_errors": "1",
            "rx_overflows": "0",
            "deadline_trips": "0",
            "motor_on": "false",
        }
        for k, v in expect.items():
            if f.get(k) != v:
                failures.append(f"summary {k}={f.get(k)}, expected {v}")
        lo, _, hi = f.get("period_core_clocks", "0..0").partition("..")
        if not (int(lo) >= 168 * 1900 and int(hi) <= 168 * 2200):
            failures.append(f"tick period {lo}..{hi} core clocks, not within 1.9-2.2 ms")
        if int(f.get("motor_on_ticks", "0")) < 1:
            failures.append("the motor never ran while commanded")
    if qemu.returncode != 0:
        failures.append(f"QEMU exit status {qemu.returncode}")
    print(
        f"endoctl-stm32f4-link: samples={len(samples)} commands_sent={sent} "
        f"first_seq={samples[0]['seq'] if samples else '-'} "
        f"watchdog_samples={sum(1 for s in samples if s['status'] & (1 << 17))}"
    )
    for f in failures:
        print(f"FAIL: {f}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
