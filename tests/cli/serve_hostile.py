#!/usr/bin/env python3
"""Hostile clients against a running `bulge serve` (docs/serve.md, docs/security.md).

Used by serve_hostile_test.sh: python3 serve_hostile.py PORT TOKEN CHECK, where CHECK is
"slowloris", "deadline" or "burst". Loopback only; every loop and wait is bounded.
Prints what it saw, exits 1 with the reason when the server failed the check.
"""
import asyncio
import socket
import sys
import threading
import time

HOST = "127.0.0.1"


def request(port, token, path="/api/version"):
    return (f"GET {path}?token={token} HTTP/1.1\r\nHost: {HOST}:{port}\r\n"
            "Connection: close\r\n\r\n").encode()


def status_of(reply):
    if not reply.startswith(b"HTTP/1.1 "):
        return None
    return int(reply[9:12])


def exchange(port, token, timeout):
    """One real request on a fresh connection; returns (status, seconds)."""
    start = time.monotonic()
    with socket.create_connection((HOST, port), timeout=timeout) as s:
        s.settimeout(max(0.01, timeout - (time.monotonic() - start)))
        s.sendall(request(port, token))
        data = b""
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
            if time.monotonic() - start > timeout:
                break
    return status_of(data), time.monotonic() - start


def slow_client(port, stop, opened):
    """Sends a request head a byte every 0.5 s, and starts again when the server closes it."""
    head = f"GET / HTTP/1.1\r\nHost: {HOST}:{port}\r\nX-Slow: {'a' * 200}\r\n\r\n".encode()
    while not stop.is_set():
        try:
            with socket.create_connection((HOST, port), timeout=5) as s:
                opened.append(1)
                for i in range(len(head) - 4):  # never the final blank line
                    if stop.is_set():
                        return
                    s.sendall(head[i:i + 1])
                    stop.wait(0.5)
        except OSError:
            stop.wait(0.1)


def slowloris(port, token):
    stop = threading.Event()
    opened = []
    slow = [threading.Thread(target=slow_client, args=(port, stop, opened), daemon=True)
            for _ in range(20)]
    for t in slow:
        t.start()
    time.sleep(2)  # every slow connection open and trickling
    worst = 0.0
    failures = []
    try:
        for i in range(50):
            try:
                status, seconds = exchange(port, token, timeout=2.0)
            except OSError as e:
                failures.append(f"request {i}: {e}")
                continue
            worst = max(worst, seconds)
            if status != 200 or seconds > 2.0:
                failures.append(f"request {i}: status {status} after {seconds:.2f} s")
            time.sleep(0.1)  # spread over ~5 s, while the slow heads keep coming
    finally:
        stop.set()
        for t in slow:
            t.join(timeout=5)
    print(f"slowloris: {len(opened)} slow connections opened; 50 real requests, "
          f"slowest {worst:.2f} s, {len(failures)} failed")
    if len(opened) < 20:
        return f"only {len(opened)} slow connections could be opened"
    if failures:
        return "real requests starved: " + "; ".join(failures[:5])
    return None


def deadline(port, token):
    """A head that keeps coming, a byte every 0.5 s, is cut at the total deadline."""
    head = f"GET / HTTP/1.1\r\nHost: {HOST}:{port}\r\nX-Slow: {'a' * 400}".encode()
    start = time.monotonic()
    reply = b""
    with socket.create_connection((HOST, port), timeout=5) as s:
        s.settimeout(0.5)
        for i in range(len(head)):
            if time.monotonic() - start > 30:
                return "the slow head was still accepted after 30 s"
            try:
                s.sendall(head[i:i + 1])
            except OSError:
                break  # closed by the server
            try:
                chunk = s.recv(65536)
                if not chunk:
                    break
                reply += chunk
                if b"\r\n\r\n" in reply:
                    break
            except socket.timeout:
                continue
            except OSError:
                break
    seconds = time.monotonic() - start
    print(f"deadline: the server ended the slow head after {seconds:.1f} s with "
          f"{status_of(reply)}")
    if seconds > 30:
        return f"the slow head was cut only after {seconds:.1f} s"
    if status_of(reply) not in (408, None):
        return f"unexpected reply {reply[:80]!r}"
    return None


def keep_alive_request(port, token):
    return (f"GET /api/version?token={token} HTTP/1.1\r\nHost: {HOST}:{port}\r\n\r\n").encode()


async def read_reply(reader):
    head = await reader.readuntil(b"\r\n\r\n")
    length = 0
    for line in head.split(b"\r\n"):
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"content-length":
            length = int(value.strip())
    await reader.readexactly(length)
    return status_of(head)


async def burst_one(port, token, gate, results, latencies, index):
    """Two requests on one keep-alive connection, a second apart, as a page makes them."""
    try:
        reader, writer = await asyncio.wait_for(asyncio.open_connection(HOST, port), 20)
    except (OSError, asyncio.TimeoutError) as e:
        results[index] = f"connect: {e!r}"
        return
    try:
        await gate.wait()
        writer.write(keep_alive_request(port, token))
        await writer.drain()
        first = await asyncio.wait_for(read_reply(reader), 20)
        latencies[index] = time.monotonic() - gate.opened_at
        await asyncio.sleep(1)
        sent = time.monotonic()
        writer.write(request(port, token))
        await writer.drain()
        second = await asyncio.wait_for(read_reply(reader), 20)
        latencies[index] = max(latencies[index], time.monotonic() - sent)
        results[index] = 200 if first == second == 200 else f"statuses {first}, {second}"
    except (OSError, asyncio.TimeoutError, asyncio.IncompleteReadError) as e:
        results[index] = f"no reply: {e!r}"
    finally:
        writer.close()


async def burst_all(port, token, count):
    gate = asyncio.Event()
    results = [None] * count
    latencies = [0.0] * count
    tasks = [asyncio.create_task(burst_one(port, token, gate, results, latencies, i))
             for i in range(count)]
    await asyncio.sleep(0.5)  # the connections are made together, then all send at once
    gate.opened_at = time.monotonic()
    gate.set()
    await asyncio.gather(*tasks)
    return results, latencies


def burst(port, token):
    count = 500
    results, latencies = asyncio.run(burst_all(port, token, count))
    answered = sum(1 for r in results if r == 200)
    print(f"burst: {answered} of {count} concurrent clients had both their requests answered "
          f"200, the slowest reply after {max(latencies):.2f} s")
    if answered != count:
        bad = [r for r in results if r != 200]
        return f"{count - answered} unanswered, e.g. {bad[:3]}"
    return None


def main():
    port, token, check = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    problem = {"slowloris": slowloris, "deadline": deadline, "burst": burst}[check](port, token)
    if problem:
        print(f"FAIL: {check}: {problem}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
