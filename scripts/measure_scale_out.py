#!/usr/bin/env python3
"""Measures the scale-out figures of docs/deployment.md on a PostgreSQL server.

  scripts/measure_scale_out.py [--binary target/release/beamopt] [--admin postgres://…/test]

Each measurement gets a fresh database (dropped afterwards), one API node
(`beamopt serve --workers 0`) and N `beamopt worker --threads 1` processes:

1. evaluations per second with 1 and with 2 worker processes: `examples/m-shape.json` (population
   100, 200 generations) submitted `--jobs` times with seeds 1.., workers started once every
   job is queued; evaluations of all jobs / wall time from the workers' start to the last job's end;
2. jobs per second the queue sustains: `--tiny` tiny jobs (the M-shape problem with population 4
   and 1 generation) and 8 worker processes, measured the same way;
and for each, the database's committed transactions (pg_stat_database.xact_commit, including
this script's one poll a second) in all and per second. Only the standard library; talks to
PostgreSQL through `psql`.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import urllib.request
import uuid

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def psql(admin, sql):
    out = subprocess.run(["psql", admin, "-Atc", sql], check=True, capture_output=True, text=True)
    return out.stdout.strip()


def request(method, url, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method,
                                 headers={"content-type": "application/json"})
    with urllib.request.urlopen(req) as response:
        return json.loads(response.read() or b"null")


def start(binary, args, logs):
    log = open(os.path.join(logs, f"{uuid.uuid4()}.log"), "w")
    env = dict(os.environ, RUST_LOG="warn")
    env.pop("DATABASE_URL", None)
    return subprocess.Popen([binary] + args, stdout=subprocess.PIPE, stderr=log, text=True, env=env)


def measure(binary, admin, documents, workers, logs):
    name = f"beamopt_measure_{uuid.uuid4().hex}"
    psql(admin, f'CREATE DATABASE "{name}"')
    url = admin.rsplit("/", 1)[0] + "/" + name
    processes = []
    try:
        api = start(binary, ["serve", "--bind", "127.0.0.1:0", "--database-url", url, "--workers", "0"], logs)
        processes.append(api)
        line = api.stdout.readline()
        assert line.startswith("listening on "), f"API node: {line!r}"
        base = line.split("listening on ", 1)[1].strip()
        ids = [request("POST", f"{base}/v1/jobs", d)["id"] for d in documents]
        db = lambda sql: psql(url, sql)
        xact = f"SELECT xact_commit FROM pg_stat_database WHERE datname = '{name}'"
        commits_before = int(db(xact))
        t0 = db("SELECT now()")
        for _ in range(workers):
            processes.append(start(binary, ["worker", "--database-url", url, "--threads", "1"], logs))
        # Polled once a second through the database (one transaction each), timed by the
        # database's own clock: the workers' start to the last job's end.
        while int(db("SELECT count(*) FROM jobs WHERE status IN ('queued', 'running')")) > 0:
            time.sleep(1.0)
        bad = db("SELECT count(*) FROM jobs WHERE status <> 'succeeded'")
        assert bad == "0", f"{bad} jobs did not succeed"
        wall = float(db(f"SELECT EXTRACT(EPOCH FROM max(finished_at) - '{t0}'::timestamptz) FROM jobs"))
        time.sleep(1.0)  # the statistics collector lags
        commits = int(db(xact)) - commits_before
        evaluations = int(db("SELECT sum((progress->>'evaluations')::bigint) FROM jobs"))
        generations = int(db("SELECT count(*) FROM generations"))
        attempts = int(db("SELECT count(*) FROM attempts"))
        # CPU seconds the worker processes used (user + system), from /proc (Linux).
        ticks = os.sysconf("SC_CLK_TCK")
        cpu = 0.0
        for p in processes[1:]:
            with open(f"/proc/{p.pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            cpu += (int(fields[11]) + int(fields[12])) / ticks
        return {"workers": workers, "jobs": len(ids), "wall_seconds": round(wall, 2),
                "evaluations": evaluations, "evaluations_per_second": round(evaluations / wall, 1),
                "jobs_per_second": round(len(ids) / wall, 2), "generations": generations,
                "attempts": attempts, "worker_cpu_seconds": round(cpu, 1),
                "evaluations_per_worker_cpu_second": round(evaluations / cpu, 1) if cpu else None,
                "load_average": os.getloadavg()[0], "transactions": commits, "transactions_per_second": round(commits / wall, 1)}
    finally:
        for p in processes:
            p.kill()
            p.wait()
        psql(admin, f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--binary", default=os.path.join(ROOT, "target/release/beamopt"))
    parser.add_argument("--admin", default=os.environ.get(
        "BEAMOPT_TEST_POSTGRES", "postgres://postgres@127.0.0.1:5432/test"))
    parser.add_argument("--jobs", type=int, default=4, help="M-shape jobs per evaluation run")
    parser.add_argument("--tiny", type=int, default=400, help="tiny jobs in the queue run")
    args = parser.parse_args()
    with open(os.path.join(ROOT, "examples/m-shape.json")) as f:
        m_shape = json.load(f)

    def with_seed(seed, population=None, generations=None):
        d = json.loads(json.dumps(m_shape))
        d["algorithm"]["seed"] = seed
        if population is not None:
            d["algorithm"]["population"] = population
            d["algorithm"]["initial"] = d["algorithm"]["initial"][:population]
        if generations is not None:
            d["algorithm"]["generations"] = generations
        return d

    logs = tempfile.mkdtemp(prefix="beamopt-measure-")
    results = []
    for workers in (1, 2):
        docs = [with_seed(s) for s in range(1, args.jobs + 1)]
        results.append(("m-shape", measure(args.binary, args.admin, docs, workers, logs)))
        print(json.dumps(results[-1]), flush=True)
    tiny = [with_seed(s, population=4, generations=1) for s in range(1, args.tiny + 1)]
    results.append(("tiny", measure(args.binary, args.admin, tiny, 8, logs)))
    print(json.dumps(results[-1]), flush=True)
    print(f"logs in {logs}", file=sys.stderr)


if __name__ == "__main__":
    main()
