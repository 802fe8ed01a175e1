#!/usr/bin/env python3
"""An autopilot's end of a MAVLink link, spoken by pymavlink: the reference implementation
alight's MAVLink backend is checked against (backend/alight-mavlink/tests/pymavlink.rs).

It listens on a loopback UDP port and:
- decodes every datagram alight sends with pymavlink (MAVLink 2, common dialect) and prints
  each message as one JSON line on stdout: {"type", "src_system", "src_component", "fields"};
- encodes with pymavlink whatever the test asks for on stdin (one JSON object a line):
    {"op": "send", "type": "ATTITUDE", "src_component": 1, "fields": {...}}
        a message of the common dialect with these field values (MAVLink 2: pymavlink drops
        the payload's trailing zero bytes, as every MAVLink 2 sender must);
    {"op": "heartbeat", "fields": {...}}
        the heartbeat it sends every 0.2 s from now on (none until the first; null: silence);
    {"op": "deny", "command": 531}
        answer that command with MAV_RESULT_DENIED from now on;
    {"op": "quiet", "command": 176}
        never answer that command;
- answers COMMAND_LONG with COMMAND_ACK (ACCEPTED unless denied); MAV_CMD_DO_SET_MODE also
  sets the heartbeat's custom_mode from param2 (ArduCopter's numbering) or, when the heartbeat
  says PX4, from param2 and param3 (PX4's main and sub mode).

Floats that are not numbers are printed as the string "nan" (JSON has no NaN).
"""

import json
import math
import os
import socket
import sys
import threading
import time

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

SYSTEM = 1
AUTOPILOT = 1


def plain(value):
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, bytes):
        return list(value)
    return value


class Peer:
    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.lock = threading.Lock()
        self.alight = None
        self.heartbeat = None
        self.denied = set()
        self.quiet = set()
        self.out = threading.Lock()
        # One encoder per sending component; sequence numbers per component.
        self.encoders = {}
        self.decoder = mavlink2.MAVLink(None, srcSystem=255, srcComponent=0)
        self.decoder.robust_parsing = True

    def encoder(self, component):
        if component not in self.encoders:
            self.encoders[component] = mavlink2.MAVLink(None, srcSystem=SYSTEM, srcComponent=component)
        return self.encoders[component]

    def emit(self, record):
        with self.out:
            sys.stdout.write(json.dumps(record) + "\n")
            sys.stdout.flush()

    def send(self, type_name, fields, component=AUTOPILOT):
        cls = mavlink2.mavlink_map[getattr(mavlink2, "MAVLINK_MSG_ID_" + type_name)]
        names = cls.fieldnames
        missing = [n for n in names if n not in fields]
        if missing:
            raise ValueError(f"{type_name}: fields missing: {missing}")
        message = cls(*[fields[n] for n in names])
        with self.lock:
            to = self.alight
            data = message.pack(self.encoder(component))
        if to is not None:
            self.sock.sendto(data, to)

    def receive(self):
        while True:
            data, sender = self.sock.recvfrom(65536)
            with self.lock:
                self.alight = sender
            for message in self.decoder.parse_buffer(data) or []:
                if message.get_type() == "BAD_DATA":
                    self.emit({"type": "BAD_DATA", "fields": {"reason": str(message.reason)}})
                    continue
                fields = {n: plain(getattr(message, n)) for n in message.fieldnames}
                self.emit(
                    {
                        "type": message.get_type(),
                        "src_system": message.get_srcSystem(),
                        "src_component": message.get_srcComponent(),
                        "fields": fields,
                    }
                )
                if message.get_type() == "COMMAND_LONG":
                    self.answer(message)

    def answer(self, command):
        if command.command in self.quiet:
            return
        if command.command == mavlink2.MAV_CMD_DO_SET_MODE and self.heartbeat is not None:
            if self.heartbeat["autopilot"] == mavlink2.MAV_AUTOPILOT_PX4:
                # px4_custom_mode.h: main mode in bits 16..24, sub mode in 24..32.
                self.heartbeat["custom_mode"] = (int(command.param2) << 16) | (int(command.param3) << 24)
            else:
                self.heartbeat["custom_mode"] = int(command.param2)
        result = (
            mavlink2.MAV_RESULT_DENIED if command.command in self.denied else mavlink2.MAV_RESULT_ACCEPTED
        )
        self.send(
            "COMMAND_ACK",
            {
                "command": command.command,
                "result": result,
                "progress": 0,
                "result_param2": 0,
                "target_system": command.get_srcSystem(),
                "target_component": command.get_srcComponent(),
            },
        )
        if command.command == mavlink2.MAV_CMD_DO_SET_MODE and self.heartbeat is not None:
            self.send("HEARTBEAT", self.heartbeat)

    def beat(self):
        while True:
            if self.heartbeat is not None:
                self.send("HEARTBEAT", self.heartbeat)
            time.sleep(0.2)


def main():
    peer = Peer()
    threading.Thread(target=peer.receive, daemon=True).start()
    threading.Thread(target=peer.beat, daemon=True).start()
    peer.emit({"type": "READY", "fields": {"port": peer.sock.getsockname()[1]}})
    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        request = json.loads(line)
        op = request["op"]
        if op == "send":
            peer.send(request["type"], request["fields"], request.get("src_component", AUTOPILOT))
        elif op == "heartbeat":
            peer.heartbeat = dict(request["fields"]) if request["fields"] is not None else None
        elif op == "deny":
            peer.denied.add(request["command"])
        elif op == "quiet":
            peer.quiet.add(request["command"])
        else:
            raise ValueError(f"unknown op {op!r}")


if __name__ == "__main__":
    main()
