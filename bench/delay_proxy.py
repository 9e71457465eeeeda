#!/usr/bin/python3
"""A TCP proxy that adds delay and models packet loss, for bench/farm_scale.sh
on a kernel without sch_netem (this machine's Firecracker guest kernel has
only tbf, htb and pfifo qdiscs, so `tc qdisc ... netem` answers "Specified
qdisc kind is unknown").

    delay_proxy.py --listen HOST --ports P1,P2,... --to HOST:PORT --rtt-ms D --loss PCT

One listening port per worker, all forwarded to the coordinator. Every chunk
read from either side is delivered D/2 later (so each round trip takes D more),
in order. Loss: each 1448-byte segment of a chunk is lost with probability
PCT %, and each loss delays the chunk (and, in order, everything after it on
that connection) by Linux's minimum retransmission timeout plus the round
trip, 200 ms + D, as a tail loss recovered by the RTO would. A model of TCP
over a lossy link, not the real thing: fast retransmit, which recovers a
loss in about one round trip when more segments follow, is not modelled, so
the penalty is an upper bound for large transfers. Standard library only."""

import argparse
import asyncio
import random
import sys

SEGMENT = 1448
RTO_MIN_S = 0.2


async def pipe(reader, writer, one_way_s, loss, penalty_s, rng):
    loop = asyncio.get_running_loop()
    queue = asyncio.Queue()

    async def sender():
        while True:
            at, data = await queue.get()
            wait = at - loop.time()
            if wait > 0:
                await asyncio.sleep(wait)
            if data is None:
                try:
                    writer.write_eof()
                except (OSError, RuntimeError):
                    pass
                return
            writer.write(data)
            try:
                await writer.drain()
            except OSError:
                return

    task = asyncio.create_task(sender())
    last = 0.0
    try:
        while True:
            try:
                data = await reader.read(65536)
            except OSError:
                data = b""
            at = loop.time() + one_way_s
            if data and loss > 0:
                segments = (len(data) + SEGMENT - 1) // SEGMENT
                at += penalty_s * sum(1 for _ in range(segments) if rng.random() < loss)
            at = max(at, last)  # in order, as TCP delivers
            last = at
            queue.put_nowait((at, data or None))
            if not data:
                break
    finally:
        await task


async def serve(args):
    rng = random.Random(args.seed)
    to_host, to_port = args.to.rsplit(":", 1)
    one_way = args.rtt_ms / 2000.0
    loss = args.loss / 100.0
    penalty = RTO_MIN_S + args.rtt_ms / 1000.0

    async def handle(r, w):
        try:
            ur, uw = await asyncio.open_connection(to_host, int(to_port))
        except OSError:
            w.close()
            return
        await asyncio.gather(pipe(r, uw, one_way, loss, penalty, rng),
                             pipe(ur, w, one_way, loss, penalty, rng), return_exceptions=True)
        for x in (w, uw):
            x.close()

    servers = [await asyncio.start_server(handle, args.listen, int(p))
               for p in args.ports.split(",")]
    print("delay_proxy: %d ports, rtt +%g ms, loss %g%%" % (len(servers), args.rtt_ms, args.loss),
          flush=True)
    await asyncio.gather(*(s.serve_forever() for s in servers))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--listen", required=True)
    ap.add_argument("--ports", required=True)
    ap.add_argument("--to", required=True)
    ap.add_argument("--rtt-ms", type=float, default=0)
    ap.add_argument("--loss", type=float, default=0)
    ap.add_argument("--seed", type=int, default=17)
    asyncio.run(serve(ap.parse_args()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
