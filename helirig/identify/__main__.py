"""``python -m helirig.identify [worked] [--out DIR]``: the whole path on the worked example's
unknown rig; ``python -m helirig.identify campaign [--count N] [--workers N | --scheduler ADDRESS]
[--out DIR]``: the campaign
(docs/identification.md). FMUs from build/ (python build_fmu.py)."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from helirig.design.closed_loop_figures import TARGETS
from helirig.identify.loop import BUILD


def _worked(out: Path, build: Path) -> int:
    from helirig.identify.rig import WORKED
    from helirig.identify.worked import (
        LQG_PRINTED,
        LQG_TAKEOFF,
        PID_PRINTED,
        compare,
        identify,
        redesign,
    )

    t0 = time.time()
    found = identify(WORKED, out, build)
    print(f"unknown rig {WORKED.name}: identified in {time.time() - t0:.0f} s; reading kept: "
          f"{'corrected' if found.reading else 'printed'}")
    print("| reading | status | cost |")
    print("|---|---|---|")
    for reading, res in found.results.items():
        print(f"| {'corrected' if reading else 'printed'} | {res.get('status')} | "
              f"{res.get('cost', float('nan')):.6g} |")
    truth = WORKED.truth()
    print("\n| parameter | truth | estimate | ± std | 95 % interval | flags |")
    print("|---|---|---|---|---|---|")
    for name, e in found.results[found.reading]["parameters"].items():
        lo, hi = e["ci95"]
        flags = "truth inside" if lo <= truth[name] <= hi else "TRUTH OUTSIDE"
        if e.get("at_bound"):
            flags += f", at the {e['at_bound']} bound"
        print(f"| {name} | {truth[name]:.6g} | {e['value']:.6g} | {e['std']:.3g} | "
              f"[{lo:.6g}, {hi:.6g}] | {flags} |")
    design = redesign(found.parameters_file, out / "lqg_identified.yaml", build / "Helicopter.fmu")
    print(f"wrote {found.parameters_file} and {out / 'lqg_identified.yaml'}")
    figs = compare(WORKED, {"PID (printed model)": PID_PRINTED,
                            "LQG (printed model)": LQG_PRINTED,
                            "LQG (identified model)": {**design, **LQG_TAKEOFF}}, build)
    print("\n| figure | target | " + " | ".join(figs) + " |")
    print("|---|---|" + "---|" * len(figs))
    for key, target in TARGETS.items():
        print(f"| {key} | {target} | " + " | ".join(f"{f[key]:.3g}" for f in figs.values())
              + " |")
    return 0


def _campaign(count: int, workers: int | None, scheduler: str | None, out: Path,
              build: Path) -> int:
    from helirig.identify.campaign import run_campaign
    from helirig.identify.record import errors, plot, summary
    from helirig.identify.rig import campaign_rigs

    t0 = time.time()
    record = out / "rigs.jsonl"
    rigs = campaign_rigs(count)     # run i of both readings after another: a campaign
    rigs = [r for pair in zip(rigs[:count], rigs[count:], strict=True) for r in pair]
    results = run_campaign(rigs, workers, scheduler, build=build, record=record)
    print(f"{len(results)} rigs in {time.time() - t0:.0f} s (each rig's result in {record})")
    for r in results:   # every rig: the costs per reading (inf: not converged), what came out
        costs = ", ".join(f"{'corrected' if k else 'printed'} {v:.6g}"
                          for k, v in r.costs.items())
        kept = "-" if r.reading is None else ("corrected" if r.reading else "printed")
        print(f"  {r.rig.name}: costs {costs} (noise {r.noise_cost:.0f}"
              f"{', with the further starts' if r.multistart else ''}); kept {kept}; "
              f"identified LQG {'meets' if r.identified_ok else 'misses'}, printed LQG "
              f"{'meets' if r.printed_ok else 'misses'} every target"
              + (f"; {r.error}" if r.error else ""))
    print("\n".join(summary(results)))
    print()
    print("\n".join(errors(results)))
    print(f"wrote {plot(results, out / 'campaign.png')}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    top = argparse.ArgumentParser(prog="python -m helirig.identify",
                                  description="identification of unknown rigs "
                                              "(docs/identification.md)")
    sub = top.add_subparsers(dest="command")
    worked = sub.add_parser("worked", help="the worked example (default)")
    worked.add_argument("--out", type=Path, default=Path("results/identify"))
    campaign = sub.add_parser("campaign", help="the campaign of unknown rigs, on dask")
    campaign.add_argument("--count", type=int, default=100, help="rigs per reading")
    campaign.add_argument("--workers", type=int, default=None,
                          help="local dask workers (default: one per core; 0: no dask)")
    campaign.add_argument("--scheduler", default=None,
                          help="the address of a running dask scheduler (instead of a local "
                               "cluster); its workers must see this checkout and build/")
    campaign.add_argument("--out", type=Path, default=Path("results/identify_campaign"),
                          help="where rigs.jsonl (one line per finished rig: a campaign "
                               "run again continues it) and campaign.png go")
    for p in (worked, campaign):
        p.add_argument("--build", type=Path, default=BUILD, help="the FMUs' folder")
    words = list(sys.argv[1:] if argv is None else argv)
    if not words or words[0] not in ("worked", "campaign", "-h", "--help"):
        words = ["worked", *words]          # the worked example is the default command
    args = top.parse_args(words)
    if args.command == "campaign":
        return _campaign(args.count, args.workers, args.scheduler, args.out, args.build)
    return _worked(args.out, args.build)


if __name__ == "__main__":
    sys.exit(main())
