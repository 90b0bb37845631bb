// The gaitopt dashboard's pages: the study list, a live study page and a trial page. Everything is drawn
// from the read-only JSON and SVG the server gives (/api/..., /plot/...); a study page follows the
// database through the server-sent events of /live and redraws without reloading.
"use strict";

const page = document.body.dataset.page;
const main = document.getElementById("main");
const live = document.getElementById("live");

function element(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) {
    if (key === "text") node.textContent = value;
    else node.setAttribute(key, value);
  }
  for (const child of children) node.append(child);
  return node;
}

async function getJson(path) {
  const response = await fetch(path, {cache: "no-store"});
  const body = await response.json();
  if (!response.ok) throw new Error(body.error || response.statusText);
  return body;
}

function number(value, digits = 4) {
  return typeof value === "number" && isFinite(value) ? String(Number(value.toPrecision(digits))) : "-";
}

function time(unixMs) {
  return unixMs ? new Date(unixMs).toISOString().replace("T", " ").replace(/\.\d+Z$/, "Z") : "-";
}

function seconds(ms) {
  return (ms / 1000).toFixed(1) + " s";
}

function studyLink(name) {
  return element("a", {href: "/study?name=" + encodeURIComponent(name), text: name});
}

function trialLink(id) {
  return element("a", {href: "/trial?id=" + id, text: String(id), "data-trial-link": String(id)});
}

function table(id, header, rows) {
  const head = element("tr", {}, ...header.map((cell) => element("th", {text: cell})));
  const body = element("tbody");
  for (const row of rows) body.append(row);
  return element("table", {id}, element("thead", {}, head), body);
}

function cells(values, attributes = {}) {
  return element("tr", attributes,
                 ...values.map((value) => value instanceof Node ? element("td", {}, value) : element("td", {text: value})));
}

function setLive(text, ok) {
  live.textContent = text;
  live.className = ok ? "live ok" : "live";
}

// Calls draw whenever the database changes (an "update" event from /live), at most once a second.
function follow(path, draw) {
  let drawing = false, again = false;
  const redraw = async (update) => {
    if (drawing) { again = true; return; }
    drawing = true;
    try {
      await draw(update);
      setLive("live: updated " + new Date().toLocaleTimeString(), true);
    } catch (error) {
      setLive("error: " + error.message, false);
    }
    setTimeout(() => { drawing = false; if (again) { again = false; redraw(null); } }, 1000);
  };
  const source = new EventSource(path);
  source.addEventListener("update", (event) => redraw(JSON.parse(event.data)));
  source.onerror = () => setLive("reconnecting to the dashboard...", false);
}

// --- The study list ---------------------------------------------------------------------------------

async function drawList() {
  const all = new URLSearchParams(location.search).get("all") === "1";
  const answer = await getJson("/api/studies" + (all ? "?all=1" : ""));
  const rows = answer.studies.map((study) => cells([
    studyLink(study.name), study.algorithm,
    study.state === "running" && study.stopped ? "stopped" : study.state + (study.archived ? " (archived)" : ""),
    study.completed + "/" + study.budget, String(study.issued), String(study.failed), number(study.best_cost, 5),
  ], {"data-study": study.name}));
  const toggle = element("a", {href: all ? "/" : "/?all=1", text: all ? "hide archived studies" : "show archived studies"});
  main.replaceChildren(element("h1", {text: "Studies"}),
                       table("studies", ["study", "algorithm", "state", "completed", "running", "failed", "best cost"], rows),
                       element("p", {}, toggle));
}

// --- A study ----------------------------------------------------------------------------------------

const plotVersion = {value: 0};

// An SVG plot; one that cannot be drawn yet (e.g. regret before any completed trial) says so instead.
function plotImage(src, id, title) {
  const img = element("img", {class: "plot", id, src, alt: title});
  img.addEventListener("error", () => img.replaceWith(element("p", {class: "no-plot", id,
      text: "(" + title + ": not available yet)"})));
  return img;
}

function plot(kind, name, title) {
  const src = "/plot/" + kind + ".svg?name=" + encodeURIComponent(name) + "&v=" + plotVersion.value;
  return element("figure", {}, plotImage(src, "plot-" + kind, title));
}

function progressBar(done, budget) {
  const bar = element("div", {class: "bar", id: "progress"});
  const filled = element("div", {class: "done"});
  filled.style.width = Math.min(100, 100 * done / Math.max(1, budget)) + "%";  // CSSOM: allowed by the CSP
  bar.append(filled);
  bar.append(element("span", {text: done + "/" + budget + " completed"}));
  return bar;
}

function runningList(trials, now) {
  const running = trials.filter((trial) => trial.state === "issued");
  if (running.length === 0) return element("p", {id: "running", text: "running: none"});
  return element("ul", {id: "running"}, ...running.map((trial) => element("li", {},
      "trial ", trialLink(trial.id), " on " + trial.agent_id + ": " + seconds(now - trial.issued_unix_ms) +
      " elapsed, deadline in " + seconds(trial.deadline_unix_ms - now))));
}

function trialsTable(answer) {
  const names = answer.parameters;
  const rows = answer.trials.map((trial) => cells([
    String(trial.seq), trialLink(trial.id), trial.state, trial.source, trial.agent_id || "-",
    ...names.map((name) => number(trial.parameters[name], 5)),
    number(trial.cost, 5), number(trial.speed_mps), number(trial.harmonic_score), time(trial.finished_unix_ms),
    trial.reason,
  ], {"data-trial-id": String(trial.id), "data-state": trial.state}));
  return table("trials", ["#", "trial", "state", "source", "agent", ...names, "cost", "speed m/s", "harmonic score",
                          "finished", "reason"], rows);
}

async function drawStudy(update) {
  const name = document.body.dataset.name;
  const show = update && update.study ? update : await getJson("/api/study?name=" + encodeURIComponent(name));
  const [trials, agents] = await Promise.all([getJson("/api/trials?name=" + encodeURIComponent(name)),
                                              getJson("/api/agents")]);
  const study = show.study;
  const now = Date.now();
  const best = study.best;
  const bestText = best ? "trial " + best.id + ", cost " + number(best.cost, 5) + ": " +
      trials.parameters.map((p) => p + "=" + number(best.parameters[p], 5)).join(" ") : "none yet";
  const state = study.state === "running" && study.stopped ? "stopped" : study.state;
  const studyAgents = agents.agents.filter((agent) => agent.study === name);
  plotVersion.value += 1;
  const plots = [plot("history", name, "cost per trial"), plot("regret", name, "regret"),
                 plot("parallel", name, "parallel coordinates")];
  if (study.algorithm === "ucl") plots.push(plot("posterior", name, "posterior"));
  const queued = (study.queued || []).map((gait) => element("li", {},
      Object.entries(gait.parameters).map(([p, v]) => p + "=" + number(v, 5)).join(" ") + " (by " + gait.requested_by + ")"));
  main.replaceChildren(
      element("h1", {text: "Study " + name}),
      element("p", {id: "summary", text: study.algorithm + ", seed " + study.seed + ": " + state + "; " +
                    study.progress.failed + " failed, " + study.progress.abandoned + " abandoned"}),
      progressBar(study.progress.completed, study.budget),
      element("p", {id: "best", text: "best so far: " + bestText}),
      runningList(trials.trials, now),
      queued.length ? element("div", {}, element("h2", {text: "Queued gaits"}), element("ul", {}, ...queued)) : "",
      element("h2", {text: "Plots"}), element("div", {class: "plots"}, ...plots),
      element("h2", {text: "Agents"}),
      table("agents", ["agent", "kind", "host", "state", "trial", "last seen", "identity"],
            studyAgents.map((agent) => cells([agent.id, agent.kind, agent.host, agent.state, String(agent.current_trial),
                                              time(agent.last_seen_unix_ms), agent.identity || "unauthenticated"]))),
      element("h2", {text: "Trials (" + trials.trials.length + ")"}), trialsTable(trials));
}

// --- A trial ----------------------------------------------------------------------------------------

async function drawTrial() {
  const id = document.body.dataset.trial;
  const answer = await getJson("/api/trial?id=" + id);
  const trial = answer.trial;
  const parameters = answer.parameter_names.map((p) => p + "=" + number(trial.parameters[p], 5)).join(" ");
  const parts = [
    element("h1", {text: "Trial " + trial.id + " of study "}, studyLink(answer.study)),
    element("p", {id: "trial-summary", text: trial.state + " (" + trial.source + ")" +
                  (trial.agent_id ? " on " + trial.agent_id : "") + ": " + parameters + "; cost " +
                  number(trial.cost, 5) + ", speed " + number(trial.speed_mps) + " m/s, harmonic score " +
                  number(trial.harmonic_score) + (trial.reason ? "; " + trial.reason : "")}),
  ];
  if (answer.has_trace) {
    const compare = new URLSearchParams(location.search).get("compare");
    const fft = "/plot/fft.svg?id=" + trial.id + (compare ? "&compare=" + encodeURIComponent(compare) : "");
    const form = element("form", {id: "compare", method: "get", action: "/trial"},
                         element("input", {type: "hidden", name: "id", value: String(trial.id)}),
                         "compare the spectrum with trial ",
                         element("input", {name: "compare", size: "6", value: compare || ""}),
                         element("button", {type: "submit", text: "overlay"}));
    parts.push(element("h2", {text: "Trace"}),
               element("figure", {}, plotImage("/plot/trace.svg?id=" + trial.id, "plot-trace",
                                               "height and position traces")),
               element("h2", {text: "Spectrum"}), form,
               element("figure", {}, plotImage(fft, "plot-fft", "FFT of the height")));
  } else {
    parts.push(element("p", {text: "This trial has no trace (" + (trial.source === "manual"
        ? "a result measured by hand" : trial.state) + ")."}));
  }
  main.replaceChildren(...parts);
}

window.gaitoptLoadedAt = Date.now();  // a reload would reset it: the browser test checks it stays
if (page === "list") follow("/live", drawList);
if (page === "study") follow("/live?name=" + encodeURIComponent(document.body.dataset.name), drawStudy);
if (page === "trial") drawTrial().then(() => setLive("", true), (error) => setLive("error: " + error.message, false));
