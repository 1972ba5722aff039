#!/usr/bin/python3
"""BipedLab wire-protocol client in Python: connect, authenticate, print the stream's joint
angles, send a mode command.

Uses the same schema (net/proto/bipedlab.proto) through Debian's python3-protobuf; the build
generates bipedlab_pb2.py into build/python. Run with Debian's interpreter:

    PYTHONPATH=build/python /usr/bin/python3 examples/python_client.py --port 7450 \
        [--host 127.0.0.1] [--key ~/.config/bipedlab/key] [--frames 20] [--mode stand] [--tls]

A resident speaks TLS 1.3 to every address that is not loopback (docs/protocol.md, "Transport
security"), keyed by a PSK derived from the key file; --tls asks for it on loopback too (a
resident started with --tls). Python's ssl module has no TLS 1.3 PSK before Python 3.13, so
the TLS connection is `openssl s_client` (Debian's openssl package) relaying the bytes.
"""
import argparse
import hashlib
import hmac
import ipaddress
import os
import socket
import struct
import subprocess
import sys
import zlib

import bipedlab_pb2 as wire

# frame header: magic 'BL', version, type, seq (u32), length (u32), crc32 (u32), little-endian
HEADER = struct.Struct("<2sBBIII")
VERSION = 1
TYPES = {"Hello": 1, "ServerInfo": 2, "AuthResponse": 3, "Subscribe": 4, "Ack": 5, "Error": 6,
         "Heartbeat": 7, "StateFrame": 8, "ModeCommand": 9}
NAMES = {v: k for k, v in TYPES.items()}


# the TLS 1.3 external PSK of a key: HMAC-SHA256(key, "bipedlab-tls13-psk-v1") (net/tls.h)
PSK_LABEL = b"bipedlab-tls13-psk-v1"


def tls_psk(key):
    return hmac.new(key, PSK_LABEL, hashlib.sha256).digest()


class TlsPipe:
    """A TLS 1.3 connection with the key's PSK through `openssl s_client`: sendall/recv as a
    socket's."""

    def __init__(self, host, port, key):
        self.proc = subprocess.Popen(
            ["openssl", "s_client", "-connect", "%s:%d" % (host, port), "-tls1_3", "-quiet",
             "-nocommands", "-psk", tls_psk(key).hex(), "-psk_identity", "bipedlab"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)

    def sendall(self, data):
        self.proc.stdin.write(data)
        self.proc.stdin.flush()

    def recv(self, n):
        data = os.read(self.proc.stdout.fileno(), n)
        if not data:
            err = self.proc.stderr.read().decode(errors="replace").strip().splitlines()
            raise RuntimeError("TLS connection closed" + (": " + err[-1] if err else ""))
        return data


def is_loopback(host):
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


class Connection:
    def __init__(self, host, port, key, tls=False):
        if tls or not is_loopback(host):
            self.sock = TlsPipe(host, port, key)
        else:
            self.sock = socket.create_connection((host, port), timeout=5)
        self.buf = b""
        self.seq = 0

    def send(self, type_name, msg):
        self.seq += 1
        payload = msg.SerializeToString()
        head = struct.pack("<2sBBII", b"BL", VERSION, TYPES[type_name], self.seq, len(payload))
        crc = zlib.crc32(payload, zlib.crc32(head)) & 0xFFFFFFFF
        self.sock.sendall(head + struct.pack("<I", crc) + payload)
        return self.seq

    def recv(self):
        while True:
            if len(self.buf) >= HEADER.size:
                magic, ver, typ, seq, length, crc = HEADER.unpack_from(self.buf)
                if magic != b"BL" or ver != VERSION:
                    raise RuntimeError("bad frame from the server")
                if len(self.buf) >= HEADER.size + length:
                    payload = self.buf[HEADER.size:HEADER.size + length]
                    if zlib.crc32(payload, zlib.crc32(self.buf[:12])) & 0xFFFFFFFF != crc:
                        raise RuntimeError("CRC mismatch")
                    self.buf = self.buf[HEADER.size + length:]
                    return NAMES.get(typ, str(typ)), payload
            data = self.sock.recv(65536)
            if not data:
                raise RuntimeError("the server closed the connection")
            self.buf += data

    def expect(self, type_name):
        typ, payload = self.recv()
        if typ == "Error":
            err = wire.Error()
            err.ParseFromString(payload)
            raise RuntimeError("server error: " + err.text)
        if typ != type_name:
            raise RuntimeError("expected %s, got %s" % (type_name, typ))
        return payload


def load_key(path):
    with open(path) as f:
        return bytes.fromhex(f.readline().strip())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=7450)
    ap.add_argument("--key", default=os.path.expanduser("~/.config/bipedlab/key"))
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--mode", default="stand", choices=["stop", "relax", "home", "stand", "gait"])
    ap.add_argument("--tls", action="store_true", help="TLS on loopback too (resident --tls)")
    a = ap.parse_args()

    key = load_key(a.key)
    c = Connection(a.host, a.port, key, a.tls)
    c.send("Hello", wire.Hello(protocol_version=VERSION, client_name="python_client.py"))
    info = wire.ServerInfo()
    info.ParseFromString(c.expect("ServerInfo"))
    print("robot %r (%s backend), session %d" % (info.robot_name, info.backend, info.session_id))
    mac = hmac.new(key, info.nonce + struct.pack("<Q", info.session_id),
                   hashlib.sha256).digest()
    c.send("AuthResponse", wire.AuthResponse(hmac=mac))
    c.expect("Ack")
    c.send("Subscribe", wire.Subscribe(role=wire.ROLE_CONTROLLER, state_stream=True))
    c.expect("Ack")

    frames = 0
    while frames < a.frames:
        typ, payload = c.recv()
        if typ != "StateFrame":
            continue
        s = wire.StateFrame()
        s.ParseFromString(payload)
        frames += 1
        knees = [s.servos[12].angle_rad, s.servos[13].angle_rad]
        print("t=%.2f s  mode=%s  knees=%.1f/%.1f deg  %s" % (
            s.time, wire.ModeKind.Name(s.mode), knees[0] * 57.2958, knees[1] * 57.2958, s.status))

    mode = getattr(wire, "MODE_" + a.mode.upper())
    seq = c.send("ModeCommand", wire.ModeCommand(mode=mode))
    while True:
        typ, payload = c.recv()
        if typ == "Ack":
            ack = wire.Ack()
            ack.ParseFromString(payload)
            if ack.ack_seq == seq:
                print("mode %s acknowledged" % a.mode)
                return 0
        elif typ == "Error":
            err = wire.Error()
            err.ParseFromString(payload)
            print("mode %s refused: %s" % (a.mode, err.text), file=sys.stderr)
            return 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (RuntimeError, OSError) as e:
        print("python_client.py: %s" % e, file=sys.stderr)
        sys.exit(1)
