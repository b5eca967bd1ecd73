"""The ``frictionga`` command: run cases in process, report on bags, sweep, benchmark."""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from .core import extras, params


def _parse_sets(items: list[str]) -> dict:
    return dict(params.parse_assignment(s) for s in items or [])


def _prepare_out(out: str) -> Path:
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise params.ParameterError(f"--out {out} exists and is not a folder")
    path.mkdir(parents=True, exist_ok=True)
    return path


def cmd_sim(args) -> int:
    from .analysis import runner, summary
    overrides = _parse_sets(args.set)
    if args.seed is not None:
        overrides["seed"] = args.seed
    p = params.load_case(args.case, overrides)  # every check before anything is written
    extras.for_params(p)
    out = _prepare_out(args.out)
    run = runner.run(p)
    s = run.summary()
    run.save_trace(out / "trace.npz")
    summary.write(out / "summary.json", s)  # last: the run's output is whole once it is there
    print(summary.describe(s))
    print(f"wrote {out / 'summary.json'} and {out / 'trace.npz'}")
    return 0


def cmd_cases(args) -> int:
    for name in params.case_names():
        print(name)
    return 0


def cmd_params(args) -> int:
    """The parameter table: name, default, accepted values, the nodes that take it."""
    for spec in params.SPECS.values():
        takes = ",".join(spec.takes) + (" (node only)" if spec.node_only else "")
        print(f"{spec.name:24s} {spec.default!r:>20}  {spec.accepts():30s} {takes:38s} "
              f"{spec.description}")
    return 0


def cmd_urdf(args) -> int:
    """The URDF of the arm for a case (and --set overrides) on stdout."""
    from .core import description
    p = params.load_case(args.case, _parse_sets(args.set))
    sys.stdout.write(description.urdf(p))
    return 0


def cmd_bench(args) -> int:
    """``python -m benchmarks ARGS`` in the checkout this package was installed from: the
    benchmarks live in the source tree (benchmarks/), apart from the installed package, which
    does not import them; the exit status is theirs."""
    root = Path(__file__).resolve().parent.parent
    if not (root / "benchmarks" / "__main__.py").is_file():
        raise params.ParameterError("the benchmarks are in the source tree (benchmarks/): run "
                                    "'python -m benchmarks ...' from a checkout of "
                                    "frictionga_ros")
    try:
        return subprocess.call([sys.executable, "-m", "benchmarks", *args.args], cwd=root)
    except KeyboardInterrupt:  # the benchmark got the same SIGINT and ends by itself
        return 130


def cmd_report(args) -> int:
    from .analysis import report
    return report.main(args)


def cmd_replay(args) -> int:
    from .analysis import replay
    return replay.main(args)


def cmd_reindex(args) -> int:
    from .analysis import reindex
    info = reindex.reindex(args.bag, args.force)
    empty = sum(1 for n in info["topics"].values() if not n)
    print(f"reindexed {args.bag}: {info['messages']} messages on {len(info['topics'])} topics"
          + (f" ({empty} of them with none)" if empty else "")
          + (f" (read up to a damaged record: {info['damaged']})" if info["damaged"] else "")
          + f"; the original kept as {info['kept']}; marked incomplete")
    return 0


def cmd_results(args) -> int:
    from .analysis import results
    return results.main(args)


def cmd_compare(args) -> int:
    from .analysis import compare_command
    return compare_command.main(args)


def cmd_sweep(args) -> int:
    from .analysis import sweep
    return sweep.main(args)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="frictionga",
        description="Liaw & Huang (1998) contact friction compensation with an on-line GA: "
                    "in-process runs, bag reports, the Table IV sweep and benchmarks.")
    sub = ap.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("sim", help="run one case in process; write summary.json and trace.npz")
    sim.add_argument("--case", default="case1",
                     help="case name (see 'frictionga cases') or a parameter file .yaml")
    sim.add_argument("--seed", type=int, default=None, help="seed (overrides the case file)")
    sim.add_argument("--set", action="append", metavar="NAME=VALUE",
                     help="override one parameter (see 'frictionga params'); repeatable")
    sim.add_argument("--out", required=True, help="output folder")
    sim.set_defaults(func=cmd_sim)

    sub.add_parser("cases", help="list the named cases").set_defaults(func=cmd_cases)
    sub.add_parser("params", help="list every parameter, its default and range").set_defaults(
        func=cmd_params)

    run_help = ("run one case through the node graph (recorder, learner, controller, plant as "
                "processes), then the report from its bag: frictionga run [--namespace NS] CASE "
                "OUTDIR [SEED] [-- ros-args for every node]; --live serves it to Foxglove; 'frictionga run "
                "--help' says more")
    rn = sub.add_parser("run", help=run_help, add_help=False)
    rn.add_argument("args", nargs=argparse.REMAINDER, metavar="CASE OUTDIR [SEED]")
    rn.set_defaults(func=None)  # main() hands `run` to the launcher before parsing
    play_help = ("play a recorded bag into the live view (Foxglove WebSocket): frictionga play "
                 "[--rate R] [--live-port N] BAG; 'frictionga play --help' says more")
    pl = sub.add_parser("play", help=play_help, add_help=False)
    pl.add_argument("args", nargs=argparse.REMAINDER, metavar="BAG")
    pl.set_defaults(func=None)  # main() hands `play` to play.py before parsing

    rep = sub.add_parser("report", help="figures and summary of a recorded run, from its bag alone")
    rep.add_argument("bag", help="rosbag2 folder written by the recorder")
    rep.add_argument("--out", required=True, help="output folder for figures/ and summary files")
    rep.add_argument("--force", action="store_true",
                     help="replace a report already in --out (never done without it)")
    rep.add_argument("--incomplete", action="store_true",
                     help="read an incomplete bag (a stopped run, a reindexed bag) as far as it "
                          "goes; the summary says complete: false")
    rep.add_argument("--no-figures", action="store_true",
                     help="summary.json and summary.md only, no figures")
    rep.add_argument("--wall", type=float, default=float("nan"),
                     help="wall time of the run in s, for summary.json (run_case.sh passes it)")
    rep.set_defaults(func=cmd_report)

    sw = sub.add_parser("sweep", help="parameter sweeps: a grid, the paper's Table IV, the "
                        "GA study; resumable, stored in Parquet, local cores or a Dask cluster")
    swsub = sw.add_subparsers(dest="which", required=True)

    def engine_args(p):
        p.add_argument("--out", required=True, help="the sweep's folder: sweep.json and the "
                       "Parquet dataset runs/ (the same command again resumes it)")
        p.add_argument("--workers", type=int, default=0,
                       help="local processes (0: one per core); not with --scheduler")
        p.add_argument("--scheduler", metavar="ADDRESS",
                       help="a Dask distributed scheduler (tcp://HOST:PORT) to run the tasks on")
        p.add_argument("--task-size", type=int, default=200,
                       help="runs per task (default 200)")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        p.add_argument("--max-runs", type=int, default=200_000,
                       help="refuse a grid of more runs (default 200,000: about 0.4 GB of "
                            "parameter sets in memory)")
        p.set_defaults(func=cmd_sweep)

    gr = swsub.add_parser("grid", help="the cartesian product of parameter values x cases x "
                          "seeds")
    gr.add_argument("--case", action="append", metavar="NAME",
                    help="a case (name or .yaml); repeatable; default case1")
    gr.add_argument("--set", action="append", metavar="NAME=V1,V2,...",
                    help="a dimension: the values of one parameter; repeatable")
    gr.add_argument("--range", action="append", metavar="NAME=LO:HI:N",
                    help="a dimension: N values from LO to HI, both included; repeatable")
    gr.add_argument("--zip", action="append", metavar="N1,N2=A1/B1,A2/B2,...",
                    help="a dimension of parameters that move together (Table IV's "
                         "mu,sigma pairs); repeatable")
    gr.add_argument("--seeds", default="1-1", metavar="A-B", help="seeds A..B (default 1-1)")
    engine_args(gr)

    t4 = swsub.add_parser("table-iv", help="the paper's Table IV: mu = 0.1 ... 1.0, sigma = 2 "
                          "mu, seeds 1..runs, case 1's settings")
    t4.add_argument("--runs", type=int, default=5, help="runs (seeds 1..runs) per friction pair")
    t4.add_argument("--mu", type=float, action="append",
                    help="true mu values (default 0.1 ... 1.0); sigma = 2 mu")
    t4.add_argument("--sigma-per-mu", type=float, default=2.0,
                    help="true sigma = this times mu (Table IV: 2)")
    t4.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter")
    engine_args(t4)

    st = swsub.add_parser("ga-study", help="the paper's GA over population x mutation "
                          "probability x bits (docs/results.md's study), heat maps")
    st.add_argument("--seeds", default="1-100", metavar="A-B",
                    help="seeds per setting (default 1-100: 10,000 runs)")
    st.add_argument("--markdown", metavar="FILE",
                    help="also write the study's section of docs/results.md into FILE")
    engine_args(st)

    pl = swsub.add_parser("plants", help="every learner against the native plant, LuGre "
                          "friction and MuJoCo, over Table IV's pairs and cases 1-2, with the "
                          "static fit of each plant's friction")
    pl.add_argument("--seeds", default="1-5", metavar="A-B", help="seeds (default 1-5)")
    engine_args(pl)

    cmp_ = sub.add_parser("compare", help="every learner (and the ideal and no compensation) "
                                          "over the same runs: Table IV, the cases, noise, "
                                          "friction ratios, with a hold phase")
    cmp_.add_argument("--out", required=True, help="output folder (new or empty)")
    cmp_.add_argument("--group", action="append",
                      help="only these groups: table_iv, cases, noise_f_n, ratio, ablation; "
                           "plants (with --law): every plant beside its frictionless run")
    cmp_.add_argument("--workers", type=int, default=0, help="processes (0: one per core)")
    cmp_.add_argument("--law", action="append", metavar="LAW[,LAW...]",
                      help="compare learners x these compensation laws ("
                      + ", ".join(params.LAWS) + ") beside the frictionless plant, the ideal "
                      "compensation and none")
    cmp_.add_argument("--set", action="append", metavar="NAME=VALUE",
                      help="a parameter of every run (e.g. engine=mujoco)")
    cmp_.add_argument("--delay", action="append", metavar="D[,D...]",
                      help="with --law: every run at each loop delay D, in samples of dt "
                           "(loop_delay = D dt), beside the frictionless plant at 0 and at D")
    cmp_.add_argument("--delay-trace", metavar="FILE",
                      help="with --law: also every run with FILE's per-command delays "
                           "(loop_delay_trace; frictionga replay --trace writes one)")
    cmp_.add_argument("--noise", action="append", metavar="LEVEL[,LEVEL...]",
                      help="the regression learners (least squares and instruments) x these "
                           "noise levels: paper, 10x, 30x, absolute, sensors, or all "
                           "(Delta mu, Delta sigma, interval coverage, tracking)")
    cmp_.add_argument("--seeds", type=int, metavar="N",
                      help="with --noise: seeds 1..N of each of Table IV's pairs (default 5)")
    cmp_.add_argument("--no-progress", action="store_true", help="no progress bar")
    cmp_.set_defaults(func=cmd_compare)

    res = sub.add_parser("results", help="docs/results.md from the outputs of reproduce.sh")
    res.add_argument("rundir", help="the OUTDIR of scripts/reproduce.sh")
    res.add_argument("--out", default="docs/results.md")
    res.set_defaults(func=cmd_results)

    rp = sub.add_parser("replay", help="rerun a recorded run in process with the loop delays "
                        "and answered samples its bag holds (a free-running graph's) and "
                        "compare it with the recording; exit 1 if they differ")
    rp.add_argument("bag", help="rosbag2 folder written by the recorder")
    rp.add_argument("--out", help="also write the comparison to this JSON file")
    rp.add_argument("--trace", metavar="FILE", help="also write each command's recorded delay "
                    "to FILE, a loop_delay_trace for frictionga sim or compare --delay-trace")
    rp.set_defaults(func=cmd_replay)

    ri = sub.add_parser("reindex", help="make a bag its recorder did not close readable again "
                        "(as ros2 bag reindex), marked incomplete")
    ri.add_argument("bag", help="rosbag2 folder with one .mcap")
    ri.add_argument("--force", action="store_true", help="rebuild a closed bag's metadata too")
    ri.set_defaults(func=cmd_reindex)
    ur = sub.add_parser("urdf", help="the URDF of the arm and the surface (from the parameter "
                        "table) on stdout")
    ur.add_argument("--case", default="case1")
    ur.add_argument("--set", action="append", metavar="NAME=VALUE")
    ur.set_defaults(func=cmd_urdf)
    bench_help = ("speed benchmarks; print figures. Takes the arguments of 'python -m "
                  "benchmarks' (from a checkout): core|graph|sweep|soak|realtime|recorder|mujoco "
                  "[--repeat N] [--samples N] [--minutes M] [--idle]")
    be = sub.add_parser("bench", help=bench_help, description=bench_help)
    be.add_argument("args", nargs=argparse.REMAINDER, metavar="BENCHMARK [OPTIONS]")
    be.set_defaults(func=cmd_bench)
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["run"]:  # its own parser (its options, its --help)
        from .launch import forked
        zygote = forked.early()  # the nodes' imports and kernels load while the run is checked
        from .launch import launcher
        return launcher.main(argv[1:], zygote=zygote)
    if argv[:1] == ["play"]:
        from .launch import play
        return play.main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except params.InputError as exc:  # a bad parameter, bag or store
        print(f"frictionga: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output that cannot be written: a missing or read-only place, a full disk
        print(f"frictionga: error: {cannot_write(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("frictionga: interrupted", file=sys.stderr)
        return 130


def cannot_write(exc: OSError) -> str:
    """One line for an OSError of a command's output: where, why. What a run writes last
    (summary.json, compare.json, a sweep's part) is whole or absent, so nothing half-written
    is left that a later run would trust."""
    where = exc.filename or "the output"
    return f"cannot write {where}: {exc.strerror or exc} ({type(exc).__name__})"


if __name__ == "__main__":
    sys.exit(main())
