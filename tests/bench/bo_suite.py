#!/usr/bin/python3
"""bo_suite: ucl against random search and Optuna's TPE on standard noisy test functions, with ucl run
through the real gaitopt-server over DDS.

Commands (from the repository's root, after deploy/setup):

    flock /tmp/gaitopt-build.lock cmake --build build/release --target gaitopt-server gaitopt bo_function_agent
    /usr/bin/python3 tests/bench/bo_suite.py --bindir build/release --srcdir . \
        --json bo_suite.json > bo_suite.md          # the full suite: 10 epochs, seed 1, domain 140
    /usr/bin/python3 tests/bench/bo_suite.py --bindir build/release --srcdir . --quick   # smoke run, < 1 min
    ctest --test-dir build/release -R bench.bo_suite_quick                             # the same, as ctest runs it

A full run (5 functions x 5 prior conditions x 10 epochs: 250 ucl studies and 20 prior studies, about 10 000
trials through the server) takes about 9 minutes on two cores, --epochs 5 about 4.5 minutes, --quick about
20 s. The Markdown table goes to stdout, progress to stderr, the JSON document to --json. Everything in the
output except "elapsed_s" and "command" is a deterministic function of --seed, --epochs, --budget, the
functions and the server's binary.

What it runs. Each function is mapped affinely from the searched gait parameters' [lower, upper] onto the
function's domain (axis d of the study's space to coordinate d of the function) and evaluated on the
study's grid (`steps` per parameter):

    branin               2-D  duty x sweep_rad                         17 x 17 = 289 arms   prior 9 x 9
    six-hump-camel       2-D  duty x sweep_rad                         21 x 11 = 231 arms   prior 11 x 6
    goldstein-price-log  2-D  duty x sweep_rad (ln of Goldstein-Price) 17 x 17 = 289 arms   prior 9 x 9
    hartmann-3           3-D  duty x sweep_rad x offset_rad            11^3 = 1331 arms     prior 6^3
    styblinski-tang-4    4-D  duty x sweep_rad x offset_rad x freq     7^4 = 2401 arms      prior 4^4

Each observation is f plus Gaussian
noise of sd = noise_fraction x (max - min of f over the grid), stated per function in the output. Every
function is run under five prior conditions of ucl:

    none       no prior key: ucl's defaults without a prior
    faithful   a prior study that is f itself
    shift      a prior study whose optimum is shifted by +0.2 of every axis (f at reflect(u - 0.2))
    scale      a prior study of 0.5 f + 0.5 range (values scaled and offset)
    region     a prior study with one region wrong: a false optimum 0.2 range below the true one, a
               Gaussian bump (radius 0.15 of the box) at the interior arm farthest from the near-optimal ones

A prior study is an algorithm-`grid` study over the same parameters and bounds on a coarser sub-grid
(every arm once, noise-free), filled by tests/bench/bo_function_agent with --prior-bias. The ucl study has
only "algorithm": {"name": "ucl", "seed": s} (its defaults) and, with a prior, "prior": {"study": ...}. One
function agent (bo_function_agent: the real agent runtime, durable outbox) answers each ucl study: it
makes a straight planar track at speed v = c - f(arm) - noise, and the study's cost.alpha = 0 makes the
server's cost -v. c is one constant per function, the same for the prior studies and the ucl studies (so
the faithful prior is exactly f, not f plus an offset). The suite reads the completed trials back with `gaitopt --db PATH trials NAME --json`
and checks that every stored cost equals f + noise - c at its arm (so the path lost nothing).

random (uniform over the grid's arms, with replacement, seeded) and TPE
(optuna.samplers.TPESampler(seed=...), an integer distribution per grid axis, ask/tell) run in this
process on the same grid, budget and noise. The noise of the k-th evaluation of an arm is the same
number for every method in an epoch (splitmix64 + Box-Muller, as in bo_function_agent.cc), so the
methods are compared on common random numbers. Per epoch e: one noise seed per function (shared by
every method and prior condition), a ucl seed per function and condition, a random seed and a TPE seed
per function; all derived from --seed by hashing.

Simple regret at t = min over the first t evaluated arms of the noise-free f - min over the grid of f.
For ucl it is also given for its recommended arm (`gaitopt best`: the arm of the best posterior mean)
after the budget. Paired wins: per epoch, ucl's regret at the budget against random's and TPE's (a tie
is |difference| <= 1e-9 x range), with the two-sided Wilcoxon signed-rank p-value of the differences
(scipy.stats.wilcoxon, zero differences dropped); and each prior condition's ucl against no-prior ucl.

The suite starts its own gaitopt-server on a private temporary database, on loopback DDS
(deploy/dds/loopback.xml) with its own domain id (--domain, default 140; GAITOPT_DOMAIN is set for
every process it starts), and stops every process it started. It exits 1 when a study does not complete,
a stored cost disagrees with the function, or the document lacks a field; never because of ucl's regret.
"""

import argparse
import hashlib
import json
import math
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time

CHECKPOINTS = (10, 20, 30)
CONDITIONS = ("none", "faithful", "shift", "scale", "region")
PRIOR_BIAS = {"faithful": "none", "shift": "shift", "scale": "scale", "region": "region"}
METHODS = ("ucl", "random", "tpe")
GAIT_PARAMETERS = (("duty", 0.2, 0.8), ("sweep_rad", 0.3, 2.5), ("offset_rad", -1.0, 1.0), ("frequency_hz", 1.5, 5.0))

# name -> (steps per axis, prior steps per axis, noise fraction of the grid's range). Prior steps pick a
# sub-grid: (steps - 1) is a multiple of (prior steps - 1), so every prior arm is an arm of the study.
FUNCTIONS = {
    "branin": ((17, 17), (9, 9), 0.05),
    "six-hump-camel": ((21, 11), (11, 6), 0.10),
    "goldstein-price-log": ((17, 17), (9, 9), 0.05),
    "hartmann-3": ((11, 11, 11), (6, 6, 6), 0.10),
    "styblinski-tang-4": ((7, 7, 7, 7), (4, 4, 4, 4), 0.05),
}
DEFAULT_FUNCTIONS = tuple(FUNCTIONS)
DEFINITION = ("simple regret at t = min over the first t evaluated arms of the noise-free f - min over the grid of f; "
              "recommended regret = f(ucl's best-posterior-mean arm after the budget) - min f")

MASK = (1 << 64) - 1


def progress(message):
    print(f"[bo_suite {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


# --- noise: the same numbers as bo_function_agent.cc -------------------------------------------------
def splitmix64(x):
    x = (x + 0x9E3779B97F4A7C15) & MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & MASK
    return x ^ (x >> 31)


def standard_normal(seed, arm, visit):
    first = splitmix64(splitmix64(splitmix64(seed & MASK) ^ arm) ^ visit)
    second = splitmix64(first)
    u1 = ((first >> 11) + 0.5) * 2.0 ** -53
    u2 = (second >> 11) * 2.0 ** -53
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


class NoisyGrid:
    """f over a grid with the noise of an epoch; counts each arm's evaluations."""

    def __init__(self, values, noise_sd, seed):
        self.values, self.noise_sd, self.seed, self.visits = values, noise_sd, seed, {}

    def noise(self, arm):
        visit = self.visits.get(arm, 0)
        self.visits[arm] = visit + 1
        return self.noise_sd * standard_normal(self.seed, arm, visit)

    def observe(self, arm):
        return self.values[arm] + self.noise(arm)


def derive_seed(*parts):
    digest = hashlib.sha256("/".join(str(p) for p in parts).encode()).digest()
    return int.from_bytes(digest[:4], "little") & 0x7FFFFFFF


# --- studies -------------------------------------------------------------------------------------------
def space(steps):
    return [{"name": name, "lower": lower, "upper": upper, "steps": n}
            for (name, lower, upper), n in zip(GAIT_PARAMETERS, steps)]


def study_file(name, steps, algorithm):
    searched = {p["name"] for p in space(steps)}
    gait = {"leg_phase_rad": [0, 0, 3.14159265, 3.14159265]}
    for parameter, value in (("duty", 0.5), ("sweep_rad", 1.0), ("offset_rad", 0.0)):
        if parameter not in searched:
            gait[parameter] = value
    if "frequency_hz" not in searched:
        gait["frequency_hz"] = 3.4
    # 2 s at 50 Hz: 100 samples, 75 after the settle time; window_hz below the lowest frequency searched.
    return {"name": name, "algorithm": algorithm, "space": space(steps), "gait": gait,
            "trial": {"duration_s": 2.0, "sample_rate_hz": 50, "settle_s": 0.5, "lease_grace_s": 30},
            "cost": {"alpha": 0.0, "harmonics": 10, "window_hz": 1.0}}


def arm_of(axes, parameters):
    arm = 0
    for axis in axes:
        value = parameters[axis["name"]]
        index = round((value - axis["lower"]) / (axis["upper"] - axis["lower"]) * (axis["steps"] - 1))
        if not 0 <= index < axis["steps"]:
            raise AssertionError(f"{axis['name']} = {value} is outside the grid")
        grid_value = axis["lower"] + (axis["upper"] - axis["lower"]) * index / (axis["steps"] - 1)
        if abs(value - grid_value) > 1e-9 * (axis["upper"] - axis["lower"]):
            raise AssertionError(f"{axis['name']} = {value} is not a grid value")
        arm = arm * axis["steps"] + index
    return arm


class Suite:
    def __init__(self, args):
        self.args = args
        self.bindir, self.srcdir = os.path.abspath(args.bindir), os.path.abspath(args.srcdir)
        self.dir = tempfile.mkdtemp(prefix="gaitopt-bo_suite-")
        self.db_path = os.path.join(self.dir, "server.db")
        self.env = dict(os.environ)
        self.env["CYCLONEDDS_URI"] = "file://" + os.path.join(self.srcdir, "deploy", "dds", "loopback.xml")
        self.env["GAITOPT_DOMAIN"] = str(args.domain)
        self.processes = []

    # processes
    def spawn(self, label, argv):
        log = open(os.path.join(self.dir, f"{label}.log"), "ab")
        process = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT, cwd=self.dir)
        log.close()
        process.label = label
        self.processes.append(process)
        return process

    def stop_all(self):
        for process in self.processes:
            if process.poll() is None:
                process.terminate()
        for process in self.processes:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()

    def log_tail(self, label, chars=3000):
        path = os.path.join(self.dir, f"{label}.log")
        return open(path, encoding="utf-8", errors="replace").read()[-chars:] if os.path.exists(path) else ""

    def cli(self, *args, db=False):
        argv = [os.path.join(self.bindir, "server", "gaitopt")] + (["--db", self.db_path] if db else []) + list(args)
        result = subprocess.run(argv, env=self.env, capture_output=True, text=True, timeout=120, cwd=self.dir)
        if result.returncode != 0:
            raise AssertionError(f"gaitopt {' '.join(args)} failed ({result.returncode}): {result.stderr.strip()}")
        return result.stdout

    def start_server(self):
        self.spawn("server", [os.path.join(self.bindir, "server", "gaitopt-server"), "--db", self.db_path])
        deadline = time.time() + 30
        while True:
            try:
                self.cli("--timeout", "2", "study", "list")
                return
            except AssertionError:
                if time.time() > deadline:
                    raise AssertionError("gaitopt-server did not answer within 30 s:\n" + self.log_tail("server"))
                time.sleep(0.3)

    def agent_argv(self, study_path, function, extra=()):
        return [os.path.join(self.bindir, "tests", "bench", "bo_function_agent"), "--study-file", study_path,
                "--function", function, *extra]

    def grid_table(self, study, function, noise_sd=0.0, bias="none"):
        path = self.write_study(study)
        argv = self.agent_argv(path, function, ["--print-grid", "--noise-sd", repr(noise_sd), "--prior-bias", bias])
        return json.loads(subprocess.run(argv, env=self.env, capture_output=True, text=True, check=True).stdout)

    def write_study(self, study):
        path = os.path.join(self.dir, study["name"] + ".json")
        with open(path, "w") as f:
            json.dump(study, f, indent=1)
        return path

    def run_study(self, study, function, extra, trials):
        """Creates the study, runs one function agent on it to the end; returns the completed trials."""
        path = self.write_study(study)
        self.cli("study", "create", path)
        name = study["name"]
        agent = self.spawn(name, self.agent_argv(path, function, ["--agent-id", f"bo-{name}", "--outbox",
                                                                  os.path.join(self.dir, f"{name}.outbox.db"),
                                                                  *extra]))
        try:
            status = agent.wait(timeout=120 + 2 * trials)
        except subprocess.TimeoutExpired:
            agent.kill()
            agent.wait()
            raise AssertionError(f"study {name}: the function agent did not finish:\n{self.log_tail(name)}")
        if status != 0:
            raise AssertionError(f"study {name}: the function agent exited {status}:\n{self.log_tail(name)}")
        document = json.loads(self.cli("--json", "trials", name, db=True))
        completed = [t for t in document["trials"] if t["state"] == "completed"]
        if len(completed) != trials:
            raise AssertionError(f"study {name}: {len(completed)} completed trials, expected {trials}")
        state = json.loads(self.cli("--json", "study", "show", name, db=True))["study"]["state"]
        if state != "completed":
            raise AssertionError(f"study {name} is {state} after its agent finished")
        return sorted(completed, key=lambda t: t["seq"])


# --- methods -------------------------------------------------------------------------------------------
def regret_curve(arms, values, minimum):
    curve, best = [], math.inf
    for arm in arms:
        best = min(best, values[arm])
        curve.append(best - minimum)
    return curve


def run_random(arm_count, budget, seed):
    import numpy
    return [int(a) for a in numpy.random.default_rng(seed).integers(0, arm_count, size=budget)]


def run_tpe(steps, budget, noisy, seed):
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    distributions = {f"x{d}": optuna.distributions.IntDistribution(0, n - 1) for d, n in enumerate(steps)}
    arms = []
    for _ in range(budget):
        trial = study.ask(distributions)
        arm = 0
        for d, n in enumerate(steps):
            arm = arm * n + trial.params[f"x{d}"]
        arms.append(arm)
        study.tell(trial, noisy.observe(arm))
    return arms


def run_ucl(suite, function, condition, epoch, setup, noise_seed):
    args = suite.args
    ucl_seed = derive_seed(args.seed, "ucl", function, condition, epoch)
    name = f"{function}-{condition}-e{epoch}"
    study = study_file(name, setup["steps"], {**args.ucl_settings, "name": "ucl", "seed": ucl_seed})
    study["budget"] = args.budget
    if condition != "none":
        study["prior"] = {"study": setup["priors"][condition]}
    started = time.time()
    trials = suite.run_study(study, function, ["--noise-sd", repr(setup["noise_sd"]), "--seed", str(noise_seed),
                                               "--speed-offset", repr(setup["speed_offset"])], args.budget)
    table, axes, offset = setup["table"], setup["table"]["space"], setup["speed_offset"]
    check = NoisyGrid(table["values"], setup["noise_sd"], noise_seed)
    arms = []
    for trial in trials:
        arm = arm_of(axes, trial["parameters"])
        expected = table["values"][arm] + check.noise(arm) - offset
        if abs(trial["cost"] - expected) > 1e-6 * (setup["range"] + abs(offset)):
            raise AssertionError(f"study {name} trial {trial['seq']}: cost {trial['cost']}, f + noise - c = {expected}")
        arms.append(arm)
    best = json.loads(suite.cli("--json", "best", name, db=True))
    chosen = best.get("posterior_best") or best.get("best")
    recommended = arm_of(axes, chosen["parameters"]) if chosen else None
    return {"seed": ucl_seed, "arms": arms, "recommended_arm": recommended, "elapsed_s": time.time() - started}


# --- statistics ----------------------------------------------------------------------------------------
def summary(samples):
    n = len(samples)
    sd = statistics.stdev(samples) if n > 1 else 0.0
    return {"mean": statistics.fmean(samples), "median": statistics.median(samples), "sd": sd,
            "se": sd / math.sqrt(n) if n else 0.0, "per_epoch": samples}


def paired(first, second, tie):
    from scipy.stats import wilcoxon
    differences = [a - b for a, b in zip(first, second)]
    wins = sum(d < -tie for d in differences)
    losses = sum(d > tie for d in differences)
    p = None
    if any(abs(d) > tie for d in differences):
        p = float(wilcoxon([0.0 if abs(d) <= tie else d for d in differences], zero_method="wilcox").pvalue)
    return {"wins": wins, "ties": len(differences) - wins - losses, "losses": losses, "wilcoxon_p": p,
            "mean_difference": statistics.fmean(differences)}


# --- the suite -----------------------------------------------------------------------------------------
def prepare_function(suite, function, conditions):
    steps, prior_steps, noise_fraction = FUNCTIONS[function]
    table = suite.grid_table(study_file(f"{function}-grid", steps, {"name": "grid"}), function)
    values = table["values"]
    minimum, maximum = min(values), max(values)
    noise_sd = noise_fraction * (maximum - minimum)
    setup = {"steps": steps, "prior_steps": prior_steps, "noise_fraction": noise_fraction, "range": maximum - minimum,
             "minimum": minimum, "maximum": maximum, "noise_sd": noise_sd, "priors": {}, "table": table}
    priors = {condition: study_file(f"{function}-prior-{condition}", prior_steps, {"name": "grid"})
              for condition in conditions if condition != "none"}
    prior_tables = {condition: suite.grid_table(prior, function, 0.0, PRIOR_BIAS[condition])
                    for condition, prior in priors.items()}
    # One speed offset c for the function's every study: a prior filled with another c would be off by the
    # difference. c keeps every speed positive: above every (biased) value by 10 noise sd.
    highest = max([maximum] + [max(t["biased_values"]) for t in prior_tables.values()])
    offset = setup["speed_offset"] = highest + 10.0 * noise_sd + 1.0
    for condition, prior in priors.items():
        name = prior["name"]
        arms = math.prod(prior_steps)
        started = time.time()
        trials = suite.run_study(prior, function, ["--prior-bias", PRIOR_BIAS[condition], "--speed-offset", repr(offset)],
                                 arms)
        table = prior_tables[condition]
        for trial in trials:
            expected = table["biased_values"][arm_of(table["space"], trial["parameters"])] - offset
            if abs(trial["cost"] - expected) > 1e-6 * (setup["range"] + abs(offset)):
                raise AssertionError(f"prior {name} trial {trial['seq']}: cost {trial['cost']}, f_bias - c = {expected}")
        setup["priors"][condition] = name
        progress(f"{name}: {arms} arms filled in {time.time() - started:.1f} s")
    return setup


def run_function(suite, function, conditions):
    args = suite.args
    setup = prepare_function(suite, function, conditions)
    values, minimum = setup["table"]["values"], setup["minimum"]
    arm_count = len(values)
    runs = {condition: [] for condition in conditions}
    baselines = {"random": [], "tpe": []}
    for epoch in range(1, args.epochs + 1):
        noise_seed = derive_seed(args.seed, "noise", function, epoch)
        random_seed = derive_seed(args.seed, "random", function, epoch)
        tpe_seed = derive_seed(args.seed, "tpe", function, epoch)
        noisy = NoisyGrid(values, setup["noise_sd"], noise_seed)
        baselines["random"].append({"seed": random_seed, "arms": run_random(arm_count, args.budget, random_seed)})
        baselines["tpe"].append({"seed": tpe_seed, "arms": run_tpe(setup["steps"], args.budget, noisy, tpe_seed)})
        for condition in conditions:
            run = run_ucl(suite, function, condition, epoch, setup, noise_seed)
            run["noise_seed"] = noise_seed
            runs[condition].append(run)
            final = regret_curve(run["arms"], values, minimum)[-1]
            tpe_final = regret_curve(baselines["tpe"][-1]["arms"], values, minimum)[-1]
            random_final = regret_curve(baselines["random"][-1]["arms"], values, minimum)[-1]
            progress(f"{function} {condition} epoch {epoch}/{args.epochs}: regret@{args.budget} ucl {final:.4g}, "
                     f"random {random_final:.4g}, tpe {tpe_final:.4g} ({run['elapsed_s']:.1f} s)")
    return setup, runs, baselines


def method_document(runs, values, minimum, checkpoints):
    curves = [regret_curve(run["arms"], values, minimum) for run in runs]
    document = {"regret": {str(t): summary([c[t - 1] for c in curves]) for t in checkpoints},
                "epochs": [{k: v for k, v in run.items() if k != "elapsed_s"} for run in runs]}
    for run in document["epochs"]:
        run["distinct_arms"] = len(set(run["arms"]))
        run["most_pulled"] = max(run["arms"].count(a) for a in set(run["arms"]))
    if runs and "recommended_arm" in runs[0]:
        document["recommended_regret"] = summary([values[run["recommended_arm"]] - minimum for run in runs])
    return document


def function_document(function, setup):
    table = setup["table"]
    values = table["values"]
    return {"name": function, "dimensions": len(setup["steps"]), "domain": table["domain"], "space": table["space"],
            "arms": len(values), "prior_space": space(setup["prior_steps"]), "prior_arms": math.prod(setup["prior_steps"]),
            "f_min": setup["minimum"], "f_max": setup["maximum"], "range": setup["range"],
            "argmin_arms": [a for a, v in enumerate(values) if v == setup["minimum"]],
            "noise_fraction": setup["noise_fraction"], "noise_sd": setup["noise_sd"],
            "speed_offset": setup["speed_offset"]}


def case_documents(function, setup, runs, baselines, checkpoints, budget):
    values, minimum = setup["table"]["values"], setup["minimum"]
    tie = 1e-9 * setup["range"]
    random_doc = method_document(baselines["random"], values, minimum, checkpoints)
    tpe_doc = method_document(baselines["tpe"], values, minimum, checkpoints)
    at = str(budget)
    none = method_document(runs["none"], values, minimum, checkpoints) if "none" in runs else None
    cases = []
    for condition, condition_runs in runs.items():
        ucl = method_document(condition_runs, values, minimum, checkpoints)
        final = ucl["regret"][at]["per_epoch"]
        case = {"function": function, "condition": condition,
                "prior_study": setup["priors"].get(condition), "methods": {"ucl": ucl, "random": random_doc, "tpe": tpe_doc},
                "paired": {"at": budget,
                           "ucl_vs_random": paired(final, random_doc["regret"][at]["per_epoch"], tie),
                           "ucl_vs_tpe": paired(final, tpe_doc["regret"][at]["per_epoch"], tie)}}
        if condition != "none" and none is not None:
            case["paired"]["ucl_vs_ucl_none"] = paired(final, none["regret"][at]["per_epoch"], tie)
        cases.append(case)
    return cases


def acceptance(cases, budget):
    at = str(budget)
    rows = []
    for case in cases:
        mean = {m: case["methods"][m]["regret"][at]["mean"] for m in METHODS}
        row = {"function": case["function"], "condition": case["condition"],
               "ucl_at_or_below_random_and_tpe": mean["ucl"] <= min(mean["random"], mean["tpe"])}
        if "ucl_vs_ucl_none" in case["paired"]:
            row["mean_difference_vs_no_prior"] = case["paired"]["ucl_vs_ucl_none"]["mean_difference"]
        rows.append(row)
    return rows


# --- output --------------------------------------------------------------------------------------------
def cell(stats):
    return f"{stats['mean']:.3g} ± {stats['se']:.2g}"


def wins(p):
    return f"{p['wins']}/{p['ties']}/{p['losses']} (p {p['wilcoxon_p']:.2g})" if p["wilcoxon_p"] is not None \
        else f"{p['wins']}/{p['ties']}/{p['losses']} (p -)"


def markdown(document):
    checkpoints = document["checkpoints"]
    budget = str(document["budget"])
    lines = [f"# bo_suite: seed {document['seed']}, {document['epochs']} epochs, budget {document['budget']}", "",
             DEFINITION + ". Cells: mean ± standard error over epochs.", "",
             "| function | dims | grid (arms) | prior grid | f range over grid | noise sd |", "|---|---|---|---|---|---|"]
    for f in document["functions"]:
        grid = " x ".join(str(a["steps"]) for a in f["space"])
        prior = " x ".join(str(a["steps"]) for a in f["prior_space"])
        lines.append(f"| {f['name']} | {f['dimensions']} | {grid} ({f['arms']}) | {prior} | {f['range']:.4g} | "
                     f"{f['noise_sd']:.4g} ({100 * f['noise_fraction']:.0f}%) |")
    lines += ["", "| function | method | prior | " + " | ".join(f"regret@{t}" for t in checkpoints) +
              " | recommended | vs random W/T/L | vs TPE W/T/L | vs no-prior ucl W/T/L |",
              "|---|---|---|" + "---|" * (len(checkpoints) + 4)]
    shown = set()
    for case in document["cases"]:
        ucl, p = case["methods"]["ucl"], case["paired"]
        lines.append(f"| {case['function']} | ucl | {case['condition']} | " +
                     " | ".join(cell(ucl["regret"][str(t)]) for t in checkpoints) +
                     f" | {cell(ucl['recommended_regret'])} | {wins(p['ucl_vs_random'])} | {wins(p['ucl_vs_tpe'])} | "
                     f"{wins(p['ucl_vs_ucl_none']) if 'ucl_vs_ucl_none' in p else ''} |")
    for case in document["cases"]:
        if case["function"] in shown:
            continue
        shown.add(case["function"])
        for method in ("random", "tpe"):
            doc = case["methods"][method]
            lines.append(f"| {case['function']} | {method} | - | " +
                         " | ".join(cell(doc["regret"][str(t)]) for t in checkpoints) + " | | | | |")
    lines += ["", f"W/T/L: epochs where ucl's regret@{budget} is lower / equal / higher; p: two-sided Wilcoxon "
              "signed-rank.", "", f"Acceptance (mean regret@{budget}): ucl at or below both random and TPE:"]
    for row in document["acceptance"]:
        extra = ""
        if "mean_difference_vs_no_prior" in row:
            extra = f"; ucl with this prior minus ucl without: {row['mean_difference_vs_no_prior']:+.4g}"
        lines.append(f"- {row['function']} / {row['condition']}: "
                     f"{'yes' if row['ucl_at_or_below_random_and_tpe'] else 'NO'}{extra}")
    return "\n".join(lines) + "\n"


def check_document(document):
    for key in ("definition", "seed", "epochs", "budget", "checkpoints", "functions", "cases", "acceptance"):
        if key not in document:
            raise AssertionError(f"document lacks {key}")
    for case in document["cases"]:
        for method in METHODS:
            regret = case["methods"][method]["regret"]
            for t in document["checkpoints"]:
                stats = regret[str(t)]
                if len(stats["per_epoch"]) != document["epochs"] or not all(math.isfinite(r) and r >= 0
                                                                            for r in stats["per_epoch"]):
                    raise AssertionError(f"{case['function']}/{case['condition']}/{method}: bad regret@{t}")
        for key in ("ucl_vs_random", "ucl_vs_tpe"):
            if not {"wins", "ties", "losses", "wilcoxon_p"} <= set(case["paired"][key]):
                raise AssertionError(f"{case['function']}/{case['condition']}: {key} incomplete")
        if "recommended_regret" not in case["methods"]["ucl"]:
            raise AssertionError(f"{case['function']}/{case['condition']}: no recommended regret")


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="See the top of tests/bench/bo_suite.py for the commands and the method.")
    parser.add_argument("--bindir", default="build/release", help="the build tree (default build/release)")
    parser.add_argument("--srcdir", default=".", help="the repository's root (default .)")
    parser.add_argument("--domain", type=int, default=140, help="DDS domain id for every process (default 140)")
    parser.add_argument("--seed", type=int, default=1, help="suite seed: every other seed is derived from it (default 1)")
    parser.add_argument("--epochs", type=int, default=10, help="paired epochs per function and prior (default 10)")
    parser.add_argument("--budget", type=int, default=30, help="trials per run (default 30)")
    parser.add_argument("--functions", default=",".join(DEFAULT_FUNCTIONS),
                        help=f"comma-separated, from {', '.join(FUNCTIONS)} (default {','.join(DEFAULT_FUNCTIONS)})")
    parser.add_argument("--conditions", default=",".join(CONDITIONS),
                        help=f"comma-separated prior conditions of ucl (default {','.join(CONDITIONS)})")
    parser.add_argument("--ucl-settings", default="{}", type=json.loads,
                        help="JSON object of algorithm settings merged into every ucl study, to try an alternative "
                             "(default {}: ucl's defaults, the only setting results are reported on)")
    parser.add_argument("--json", help="write the JSON document here")
    parser.add_argument("--keep", action="store_true", help="keep the temporary folder (database, logs)")
    parser.add_argument("--quick", action="store_true",
                        help="smoke run: branin only, 2 epochs, budget 10 (every prior condition)")
    args = parser.parse_args()
    if args.quick:
        args.functions, args.epochs, args.budget = "branin", 2, 10
    args.functions = args.functions.split(",")
    args.conditions = args.conditions.split(",")
    for function in args.functions:
        if function not in FUNCTIONS:
            parser.error(f"unknown function {function}; choose from {', '.join(FUNCTIONS)}")
    for condition in args.conditions:
        if condition not in CONDITIONS:
            parser.error(f"unknown prior condition {condition}; choose from {', '.join(CONDITIONS)}")
    if not isinstance(args.ucl_settings, dict):
        parser.error("--ucl-settings must be a JSON object")
    if not 1 <= args.epochs <= 1000 or not 1 <= args.budget <= 1000:
        parser.error("--epochs and --budget must be in [1, 1000]")
    return args


def main():
    args = parse_args()
    checkpoints = sorted({t for t in CHECKPOINTS if t <= args.budget} | {args.budget})
    suite = Suite(args)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    started = time.time()
    ok = False
    try:
        suite.start_server()
        progress(f"server on domain {args.domain}, database {suite.db_path}")
        functions, cases = [], []
        for function in args.functions:
            setup, runs, baselines = run_function(suite, function, args.conditions)
            functions.append(function_document(function, setup))
            cases += case_documents(function, setup, runs, baselines, checkpoints, args.budget)
        document = {"suite": "bo_suite", "definition": DEFINITION, "command": sys.argv, "seed": args.seed,
                    "epochs": args.epochs, "budget": args.budget, "checkpoints": checkpoints,
                    "conditions": args.conditions, "methods": list(METHODS),
                    "method_settings": {"ucl": ("algorithm {name: ucl, seed} only (defaults)" if not args.ucl_settings
                                                else "algorithm {name: ucl, seed} and " + json.dumps(args.ucl_settings)),
                                        "random": "uniform over grid arms, with replacement, numpy default_rng(seed)",
                                        "tpe": "optuna TPESampler(seed) defaults, IntDistribution per grid axis"},
                    "functions": functions, "cases": cases, "acceptance": acceptance(cases, args.budget)}
        check_document(document)
        document["elapsed_s"] = time.time() - started
        if args.json:
            with open(args.json, "w") as f:
                json.dump(document, f, indent=1)
        sys.stdout.write(markdown(document))
        progress(f"done in {document['elapsed_s']:.0f} s")
        ok = True
    except (AssertionError, subprocess.CalledProcessError, OSError, ValueError, KeyError) as failure:
        print(f"bo_suite: {failure}", file=sys.stderr)
    finally:
        suite.stop_all()
        if ok and not args.keep:
            shutil.rmtree(suite.dir, ignore_errors=True)
        else:
            progress(f"files kept in {suite.dir}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
