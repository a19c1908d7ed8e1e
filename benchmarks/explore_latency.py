"""Latency of one slider move in the book's explorers (tsompc.explore).

    python benchmarks/explore_latency.py            # about 10 s after compilation
    python benchmarks/explore_latency.py --repeat 5

A slider move re-simulates the 5 s unit step of the reproduction protocol
(``Protocol()``: Euler plant, 500 samples), measures it (step metrics and the FoD of Eq 9)
and redraws the figure into the PNG of the ``ipywidgets.Image``, plus the HTML table.
For each explorer this prints the median and the largest wall time of a move over
``--repeat`` moves of every slider (alternately up and down by 10 %), split into

* ``simulate_ms`` -- :func:`tsompc.explore.explore` alone (closed loop and metrics);
* ``move_ms``     -- the whole callback: simulate, redraw, PNG, table (what the reader waits for);

and, last, one JSON line with these numbers.  The kernel-to-browser round trip of the
widget messages (a ~20 kB PNG and the table) is not included: ``tests/test_jupyterlab.py``
measures a move in JupyterLab from the input event to the new image and table in the page.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from tsompc.explore import ctc_explorer, explore, mpc_explorer


def measure(make, kind: str, repeat: int) -> dict:
    box = make()                                   # first call compiles / loads the numba cache
    moves, sims = [], []
    for k in range(repeat):
        for name, slider in box.sliders.items():
            if slider.disabled:
                continue
            factor = 1.1 if k % 2 == 0 else 1 / 1.1
            target = min(max(slider.value * factor, 10 ** slider.min), 10 ** slider.max)
            t0 = time.perf_counter()
            slider.value = target
            moves.append(time.perf_counter() - t0)
            params = box.result.params
            t0 = time.perf_counter()
            explore(kind, params)
            sims.append(time.perf_counter() - t0)
    return {"kind": kind, "moves": len(moves),
            "simulate_ms": round(1e3 * statistics.median(sims), 1),
            "move_ms": round(1e3 * statistics.median(moves), 1),
            "move_max_ms": round(1e3 * max(moves), 1)}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=4, help="moves of every slider (default 4)")
    args = parser.parse_args(argv)
    out = {}
    for make, kind in ((mpc_explorer, "mpc"), (ctc_explorer, "ctc")):
        r = measure(make, kind, args.repeat)
        print(f"{kind}: {r['moves']} slider moves, simulate {r['simulate_ms']} ms, "
              f"whole move {r['move_ms']} ms (median), {r['move_max_ms']} ms (largest)")
        out[kind] = r
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
