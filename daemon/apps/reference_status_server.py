#!/usr/bin/env python3
"""The reference thermoform-daemon-bench compares thermoformd with: a minimal single-threaded asyncio
JSON-RPC 2.0 server (the class of server Moonraker is) on a Unix socket, newline-framed like thermoformd,
that parses every request and answers `machine.status` with the result in RESULT_FILE (thermoformd's own
status, so both servers send the same bytes) and every other method with -32601."""
import argparse
import asyncio
import json
import os
import signal


async def serve(socket_path: str, result: object) -> None:
    async def client(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            while line := await reader.readline():
                request = json.loads(line)
                if request.get("method") == "machine.status":
                    reply = {"jsonrpc": "2.0", "id": request.get("id"), "result": result}
                else:
                    reply = {"jsonrpc": "2.0", "id": request.get("id"),
                             "error": {"code": -32601, "message": "method not found"}}
                writer.write(json.dumps(reply, separators=(",", ":")).encode() + b"\n")
                await writer.drain()
        except (ConnectionError, json.JSONDecodeError):
            pass
        finally:
            writer.close()

    server = await asyncio.start_unix_server(client, path=socket_path, limit=1 << 20)
    stop = asyncio.get_running_loop().create_future()
    asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, stop.set_result, None)
    async with server:
        await stop
    os.unlink(socket_path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--socket", required=True)
    parser.add_argument("--result-file", required=True)
    args = parser.parse_args()
    with open(args.result_file, encoding="utf-8") as f:
        result = json.load(f)
    asyncio.run(serve(args.socket, result))


if __name__ == "__main__":
    main()
