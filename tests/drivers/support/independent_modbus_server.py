#!/usr/bin/python3
"""An independent Modbus TCP server (pymodbus, not the project's code) serving the documented map of
docs/modbus.md, so the project's driver is tested against a second implementation.

    independent_modbus_server.py STATE.json LOG.jsonl

STATE.json sets the inputs: {"estop": 0, "container": 1, "clip_0p1mm": 1234, "temp_0p1c": 215}.
Prints the TCP port it listens on (one line) and appends every write it receives to LOG.jsonl as
{"table": "coil"|"holding", "address": A, "values": [...]}. Outside the map: exception 2
(pymodbus's data blocks answer it)."""
import asyncio
import json
import socket
import sys

from pymodbus.datastore import ModbusSequentialDataBlock, ModbusServerContext, ModbusSlaveContext
from pymodbus.server import StartAsyncTcpServer


class LoggedBlock(ModbusSequentialDataBlock):
    def __init__(self, table, values, log_path):
        super().__init__(0, values)
        self.table = table
        self.log_path = log_path

    def setValues(self, address, values):  # noqa: N802 (pymodbus's name)
        values = values if isinstance(values, list) else [values]
        with open(self.log_path, "a", encoding="utf-8") as log:
            log.write(json.dumps({"table": self.table, "address": address, "values": [int(v) for v in values]}) + "\n")
        super().setValues(address, values)


def main():
    state = json.load(open(sys.argv[1], encoding="utf-8"))
    log_path = sys.argv[2]
    slave = ModbusSlaveContext(
        co=LoggedBlock("coil", [0, 0], log_path),
        di=ModbusSequentialDataBlock(0, [state.get("estop", 0), state.get("container", 1)]),
        ir=ModbusSequentialDataBlock(0, [state.get("clip_0p1mm", 0), 0, 0, state.get("temp_0p1c", 0x8000), 0]),
        hr=LoggedBlock("holding", [0, 0, 0], log_path),
        zero_mode=True,
    )
    context = ModbusServerContext(slaves={1: slave}, single=False)
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    print(port, flush=True)
    asyncio.run(StartAsyncTcpServer(context=context, address=("127.0.0.1", port)))


if __name__ == "__main__":
    main()
