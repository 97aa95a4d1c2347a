"""``geotruss-hw-protocol``: print the bus-load budget (``busload``) or the DBC text (``dbc``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from geotruss_hw.bus_load import bus_load
from geotruss_hw.protocol import render_dbc

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="geotruss-hw-protocol", description="GeoTrussRover CAN protocol tools."
    )
    sub = parser.add_subparsers(dest="cmd", required=True)
    p_load = sub.add_parser("busload", help="print the bus-load budget as a markdown table")
    p_load.add_argument("--rate", type=float, default=50.0, help="set-point/feedback rate [Hz]")
    p_load.add_argument("--heartbeat", type=float, default=10.0, help="heartbeat rate [Hz]")
    p_load.add_argument("--bitrate", type=float, default=1_000_000.0, help="bit rate [bit/s]")
    sub.add_parser("dbc", help="print the DBC text generated from the protocol tables")
    args = parser.parse_args(argv)
    if args.cmd == "busload":
        load = bus_load(args.rate, args.heartbeat, args.bitrate)
        print(load.table())
        print(
            f"\nworst case {100 * load.load:.1f} % of {args.bitrate / 1e6:g} Mbit/s "
            f"({'within' if load.load < 0.5 else 'OVER'} the 50 % budget)"
        )
        return 0 if load.load < 0.5 else 1
    sys.stdout.write(render_dbc())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
