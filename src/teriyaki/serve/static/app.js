// teriyaki's live page: one WebSocket session; events in, commands out. No framework, no build step.
"use strict";
const params = new URLSearchParams(location.search);
const $ = (id) => document.getElementById(id);
const SVG = "http://www.w3.org/2000/svg";
const LINK = 110; // pixels per link
const log = []; // every event, with the time it arrived: the downloadable record of the run
let layout = null, state = null, ws = null, drag = null;
let plan = [], executed = 0, buffer = [], episodes = 0, replans = 0, actions = 0, waits = [];

function connect() {
  const q = new URLSearchParams();
  for (const k of ["domain", "planner", "mode", "speed", "seed", "links", "key", "problem"]) if (params.get(k)) q.set(k, params.get(k));
  ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/v1/live?${q}`);
  ws.onopen = () => setStatus("connected", "ok");
  ws.onclose = (e) => setStatus(`closed ${e.reason || ""}`.trim(), "bad");
  ws.onmessage = (m) => { const e = JSON.parse(m.data); log.push({ received: Date.now() / 1000, ...e }); handle(e); };
}
function send(cmd) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(cmd)); }
function setStatus(text, cls) { const s = $("status"); s.textContent = text; s.className = `status ${cls || ""}`; }

function handle(e) {
  switch (e.type) {
    case "layout": layout = e; setupControls(e); break;
    case "state": if (!state || JSON.stringify(state.goal) !== JSON.stringify(e.goal)) showGoal(e);
      state = e; draw(e); $("executing").textContent = e.executing || "-";
      $("counter-disturbances").textContent = e.disturbances; markExecuting(e); break;
    case "episode-start": addPlanBreak(`episode ${episodes + 1}: ${e.planner}, ${e.mode}`); break;
    case "plan-start":
      if (e.reason !== "start") { replans += 1; note(`replan: ${e.reason}`); }
      $("counter-replans").textContent = replans; buffer = []; renderBuffer();
      if (e.reason !== "start") addPlanBreak(`replan (${e.reason})`);
      break;
    case "produced": plan.push(e.action); buffer.push(e.action); appendPlan(e.action); renderBuffer(); break;
    case "first-action":
      waits.push(e.wait_s);
      if (waits.length === 1) $("counter-first-wait").textContent = `${(e.wait_s * 1000).toFixed(1)} ms`;
      $("counter-waits").textContent = waits.map((w) => `${(w * 1000).toFixed(0)}`).join(", ") + " ms";
      break;
    case "check": check(e); break;
    case "episode": episodes += 1; $("counter-episodes").textContent = episodes;
      note(e.success ? `goal reached (${e.actions} actions, ${e.replans} replans)` : `episode ended: ${e.failure}`,
        e.success ? "ok" : "fail"); break;
    case "error": note(`error: ${e.message}`, "fail"); break;
  }
}

// ------------------------------------------------------------ controls
function setupControls(l) {
  fill($("planner"), l.planners, l.planner); fill($("mode"), l.modes, l.mode);
  fill($("domain"), l.domains || [l.domain], l.domain);
  if (l.model) { // a served model: its test tasks, or a pasted problem
    $("problem").hidden = false;
    fill($("task"), l.task === "pasted" ? [...l.tasks, "pasted"] : l.tasks, l.task);
  }
  $("speed").value = l.speed; $("speed-value").textContent = `${l.speed}x`;
  const goal = $("goal-joints"); goal.innerHTML = "";
  if (l.joints) {
    for (const j of l.joints) {
      const s = document.createElement("select"); s.id = `goal-${j}`; s.title = j;
      fill(s, l.angles.map((a) => String(parseInt(a.replace("angle", ""), 10))), null);
      goal.append(j.replace("joint", "j"), s);
    }
  } else { $("set-goal").hidden = true; $("hint").textContent = "The state as atoms; green: just became true."; }
}
function showGoal(s) { // the goal selectors follow the goal in force
  for (const [j, a] of Object.entries(s.goal_angles || {})) { const sel = $(`goal-${j}`); if (sel) sel.value = String(a); }
}
function fill(select, options, chosen) {
  select.innerHTML = "";
  for (const o of options) { const opt = new Option(o, o); opt.selected = o === chosen; select.add(opt); }
}
$("restart").onclick = () => { plan = []; buffer = []; executed = 0; $("plan").innerHTML = "";
  send({ cmd: "restart", planner: $("planner").value, mode: $("mode").value }); };
$("speed").oninput = () => { $("speed-value").textContent = `${$("speed").value}x`;
  send({ cmd: "speed", value: parseFloat($("speed").value) }); };
$("set-goal").onclick = () => {
  const angles = {}; for (const j of layout.joints) angles[j] = parseInt($(`goal-${j}`).value, 10);
  send({ cmd: "goal", angles });
};
$("domain").onchange = () => { // another domain or model: a new session, as its address says
  const q = new URLSearchParams(location.search); q.set("domain", $("domain").value); q.delete("problem");
  location.search = q.toString();
};
function newProblem(cmd) { plan = []; buffer = []; executed = 0; $("plan").innerHTML = ""; previousFacts = new Set(); send(cmd); }
$("task").onchange = () => { if ($("task").value !== "pasted") newProblem({ cmd: "problem", name: $("task").value }); };
$("load-problem").onclick = () => newProblem({ cmd: "problem", text: $("problem-text").value });
$("random-goal").onclick = () => send({ cmd: "random-goal" });
$("disturb").onclick = () => send({ cmd: "disturb" });
$("download").onclick = () => {
  const blob = new Blob([JSON.stringify({ url: location.href, events: log }, null, 1)], { type: "application/json" });
  const a = document.createElement("a"); a.href = URL.createObjectURL(blob); a.download = "teriyaki-live-log.json";
  a.click(); URL.revokeObjectURL(a.href);
};

// ------------------------------------------------------------ the plan, the buffer, the checks
function addPlanBreak(text) { const li = document.createElement("li"); li.className = "plan-break"; li.textContent = text; $("plan").append(li); }
function appendPlan(action) { const li = document.createElement("li"); li.textContent = action; li.dataset.action = action; $("plan").append(li); li.scrollIntoView({ block: "nearest" }); }
function renderBuffer() {
  const ol = $("buffer"); ol.innerHTML = "";
  for (const a of buffer) { const li = document.createElement("li"); li.textContent = a; ol.append(li); }
}
function check(e) {
  buffer.shift(); renderBuffer();
  const ok = !e.goal_changed && e.applicable;
  note(`${e.action}: goal changed? ${e.goal_changed ? "yes" : "no"} · preconditions hold? ${e.applicable ? "yes" : "no"}`,
    ok ? "ok" : "fail");
  if (ok) { actions += 1; $("counter-actions").textContent = actions; }
}
function markExecuting(e) {
  const items = [...$("plan").querySelectorAll("li[data-action]")];
  for (const li of items) li.classList.remove("current");
  if (!e.executing) return;
  const hit = items.reverse().find((li) => li.dataset.action === e.executing && !li.classList.contains("done"));
  if (hit) { hit.classList.add("current", "done"); }
}
function note(text, cls = "note") {
  const li = document.createElement("li"); li.textContent = text; li.className = cls;
  $("checks").prepend(li);
  while ($("checks").children.length > 200) $("checks").lastChild.remove();
}

// ------------------------------------------------------------ drawing
function draw(s) {
  if (layout && layout.joints) drawBar(s); else drawAtoms(s);
}
function points(angles) { // base at the origin; link k+1 leaves joint k at that joint's (absolute) angle
  const pts = [[0, 0], [LINK, 0]];
  for (const j of layout.joints) {
    const a = (angles[j] ?? 0) * Math.PI / 180, [x, y] = pts[pts.length - 1];
    pts.push([x + LINK * Math.cos(a), y - LINK * Math.sin(a)]);
  }
  return pts;
}
function el(name, attrs, parent) {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  parent.append(e); return e;
}
function drawBar(s) {
  const svg = $("world"); svg.innerHTML = "";
  const angles = drag ? { ...s.angles, [drag.joint]: drag.angle } : s.angles;
  const pts = points(angles), goal = points({ ...s.angles, ...s.goal_angles });
  el("polyline", { class: "ghost", points: goal.map((p) => p.join(",")).join(" ") }, svg);
  el("rect", { class: "base", x: -30, y: -20, width: 30, height: 40 }, svg);
  for (let i = 0; i + 1 < pts.length; i++) {
    el("line", { class: "link", x1: pts[i][0], y1: pts[i][1], x2: pts[i + 1][0], y2: pts[i + 1][1],
      "data-link": layout.links[i] }, svg);
  }
  const centre = (s.facts.find((f) => f.startsWith("(in-centre ")) || "").slice(11, -1);
  layout.joints.forEach((j, k) => {
    const [x, y] = pts[k + 1];
    const c = el("circle", { class: `joint${j === centre ? " centre" : ""}${drag && drag.joint === j ? " dragging" : ""}`,
      cx: x, cy: y, r: 12, "data-joint": j }, svg);
    c.addEventListener("pointerdown", (ev) => startDrag(ev, j, k));
    const t = el("text", { class: "angle-label", x: x + 14, y: y - 14 }, svg); t.textContent = `${j} ${angles[j]}°`;
  });
  for (const [g, l] of Object.entries(s.grasp || {})) {
    const i = layout.links.indexOf(l); if (i < 0) continue;
    const [x, y] = [(pts[i][0] + pts[i + 1][0]) / 2, (pts[i][1] + pts[i + 1][1]) / 2];
    el("rect", { class: "gripper", x: x - 9, y: y - 9, width: 18, height: 18, "data-gripper": g }, svg);
    const t = el("text", { class: "gripper-label", x: x - 16, y: y + 24 }, svg); t.textContent = g;
  }
}
function startDrag(ev, joint, k) {
  ev.preventDefault();
  const svg = $("world"), origin = points(state.angles)[k + 1];
  drag = { joint, angle: state.angles[joint] };
  const move = (e) => {
    const p = svg.createSVGPoint(); p.x = e.clientX; p.y = e.clientY;
    const q = p.matrixTransform(svg.getScreenCTM().inverse());
    const deg = Math.atan2(-(q.y - origin[1]), q.x - origin[0]) * 180 / Math.PI;
    drag.angle = ((Math.round(deg / 15) * 15) % 360 + 360) % 360; draw(state);
  };
  const up = () => {
    svg.removeEventListener("pointermove", move); window.removeEventListener("pointerup", up);
    if (drag.angle !== state.angles[joint]) send({ cmd: "set-angle", joint, angle: drag.angle });
    drag = null; draw(state);
  };
  svg.addEventListener("pointermove", move); window.addEventListener("pointerup", up);
}
let previousFacts = new Set();
function drawAtoms(s) {
  $("world").style.display = "none"; const ul = $("atoms"); ul.hidden = false; ul.innerHTML = "";
  const goal = new Set(s.goal);
  for (const f of s.facts) {
    const li = document.createElement("li"); li.textContent = f;
    if (!previousFacts.has(f) && previousFacts.size) li.classList.add("added");
    if (goal.has(f)) li.classList.add("goal");
    ul.append(li);
  }
  const missing = s.missing || s.goal.filter((g) => !s.facts.includes(g));
  if (missing.length) {
    const li = document.createElement("li"); li.id = "missing"; li.className = "missing";
    li.textContent = `goal still to reach: ${missing.join(" ")}`; ul.append(li);
  }
  previousFacts = new Set(s.facts);
}
connect();
