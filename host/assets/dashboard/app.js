// The dashboard page: the event stream in, commands out (POST /api/command, one JSON
// object each, answered with {ok, message | error}), the 3D view, the plots, the
// state table and the controls.
import { Arm3D } from './arm3d.js';
import { Plot } from './plots.js';

const $ = id => document.getElementById(id);
// The access token in this page's address (`chasles dashboard` prints it): the server
// refuses every request without it, so each one carries it — a header on commands, a
// query parameter on the event stream (EventSource sends no headers of ours).
const TOKEN = new URLSearchParams(location.search).get('token') || '';
const JOG_RENEW_MS = 100; // as `chasles jog` renews (motion::JOG_RENEW)

let arm = null;
try {
  arm = new Arm3D($('view'));
} catch (e) {
  $('view-note').textContent = `3D view unavailable: ${e.message}`;
}

const plots = {
  q: new Plot($('plots'), 'joint positions', 'rad'),
  qd: new Plot($('plots'), 'commanded velocities', 'rad/s'),
  track: new Plot($('plots'), 'tracking error', 'rad'),
  pose: new Plot($('plots'), 'pose error', 'm, rad'),
  sigma: new Plot($('plots'), 'σ_min', ''),
};
plots.track.setNames(['tracking', 'joint']);
plots.pose.setNames(['position', 'orientation']);
plots.sigma.setNames(['σ_min']);
plots.pose.setEmptyNote('no pose move: the pose error shows during pose moves');
plots.track.setEmptyNote('no move running: the errors show during moves');
plots.sigma.setEmptyNote('no σ_min reported');

const page = {
  source: null, names: [], limits: [], latest: null, connected: false,
  seqSeen: 0, rateT: performance.now(), rateN: 0,
  estopClickAt: null, estopLatencyMs: null, estopAckMs: null,
  recording: null,
};
window.dashboard = page; // for the browser tests and the curious
page.plots = plots;
// Main-thread tasks over 50 ms (they delay the e-stop click): counted for the tests.
page.longTasks = { count: 0, ms: 0, worst: 0 };
try {
  new PerformanceObserver(list => {
    for (const e of list.getEntries()) {
      page.longTasks.count++;
      page.longTasks.ms += e.duration;
      page.longTasks.worst = Math.max(page.longTasks.worst, e.duration);
    }
  }).observe({ type: 'longtask', buffered: true });
} catch (e) { /* not every browser reports long tasks */ }

function log(text, bad) {
  const li = document.createElement('li');
  li.textContent = `${new Date().toLocaleTimeString()} ${text}`;
  if (bad) li.className = 'bad';
  $('log').prepend(li);
  while ($('log').children.length > 60) $('log').lastChild.remove();
}

async function send(cmd) {
  let reply;
  try {
    const r = await fetch('/api/command', {
      method: 'POST',
      headers: { 'Content-Type': 'application/json', 'X-Chasles-Token': TOKEN },
      body: JSON.stringify(cmd),
    });
    reply = await r.json();
  } catch (e) {
    reply = { ok: false, error: `server unreachable: ${e.message}` };
  }
  if (!reply.ok) {
    $('refusal').textContent = `${cmd.type}: ${reply.error}`;
    log(`${cmd.type} refused: ${reply.error}`, true);
  } else if (cmd.type !== 'jog' || !/renewed/.test(reply.message || '')) {
    $('refusal').textContent = '';
    if (cmd.type !== 'set_joints') log(`${cmd.type}: ${reply.message}`);
  }
  return reply;
}

// ---- e-stop: always enabled, Space or Escape anywhere ----
function estop(ev) {
  page.estopClickAt = ev && ev.timeStamp ? ev.timeStamp : performance.now();
  page.estopLatencyMs = null;
  const t0 = performance.now();
  send({ type: 'estop' }).then(r => {
    if (r.ok) {
      page.estopAckMs = performance.now() - t0;
      showEstop();
    }
  });
}
function showEstop() {
  const parts = [];
  if (page.estopAckMs !== null) parts.push(`acknowledged in ${page.estopAckMs.toFixed(1)} ms`);
  if (page.estopLatencyMs !== null) parts.push(`latched in telemetry ${page.estopLatencyMs.toFixed(1)} ms after the click`);
  $('estop-info').textContent = parts.length ? `e-stop ${parts.join(', ')}` : '';
}
$('estop').addEventListener('click', estop);
document.addEventListener('keydown', ev => {
  const typing = ev.target instanceof HTMLInputElement && ev.target.type !== 'range' && ev.target.type !== 'checkbox';
  if (ev.key === 'Escape' || (ev.key === ' ' && !typing)) {
    ev.preventDefault();
    estop(ev);
  }
});
$('clear').addEventListener('click', () => send({ type: 'clear' }));
$('stop').addEventListener('click', () => send({ type: 'stop' }));

// ---- jog: held to move, released (or the page hidden) to stop ----
const JOGS = [['+X', 0, 1], ['-X', 0, -1], ['+Y', 1, 1], ['-Y', 1, -1], ['+Z', 2, 1], ['-Z', 2, -1],
  ['+RX', 3, 1], ['-RX', 3, -1], ['+RY', 4, 1], ['-RY', 4, -1], ['+RZ', 5, 1], ['-RZ', 5, -1]];
let held = null;
function jogCommand(axis, sign) {
  const twist = [0, 0, 0, 0, 0, 0];
  twist[axis] = sign * Number(axis < 3 ? $('jog-lin').value : $('jog-ang').value);
  return { type: 'jog', frame: $('jog-frame').value, twist };
}
function press(button, axis, sign, ev) {
  if (held) release();
  ev.preventDefault();
  button.classList.add('held');
  const cmd = jogCommand(axis, sign);
  held = { button, cmd, last: 0, timer: setInterval(renew, JOG_RENEW_MS) };
  renew();
}
// A page that was busy fires its late timers in a burst: renewals closer than 60 ms
// are not sent (the server would refuse them as too frequent).
function renew() {
  const now = performance.now();
  if (!held || now - held.last < 60) return;
  held.last = now;
  send(held.cmd);
}
function release() {
  if (!held) return;
  clearInterval(held.timer);
  held.button.classList.remove('held');
  held = null;
  send({ type: 'stop' });
}
for (const [label, axis, sign] of JOGS) {
  const b = document.createElement('button');
  b.type = 'button';
  b.textContent = label;
  b.id = `jog${label.replace('+', 'p').replace('-', 'm')}`;
  b.addEventListener('pointerdown', ev => press(b, axis, sign, ev));
  $('jog-buttons').appendChild(b);
}
for (const ev of ['pointerup', 'pointercancel', 'blur']) window.addEventListener(ev, release);
document.addEventListener('visibilitychange', () => { if (document.hidden) release(); });

// ---- joint move form and viewer sliders ----
$('move-form').addEventListener('submit', ev => {
  ev.preventDefault();
  const q = page.names.map((_, i) => Number($(`move-q${i}`).value));
  send({ type: 'move_joints', q, speed: Number($('move-speed').value), accel: Number($('move-accel').value) });
});
$('move-here').addEventListener('click', () => {
  if (!page.latest) return;
  page.latest.positions.forEach((v, i) => { $(`move-q${i}`).value = v.toFixed(4); });
});
let slidersPending = false;
function sendSliders() {
  if (slidersPending) return;
  slidersPending = true;
  requestAnimationFrame(() => {
    slidersPending = false;
    const q = page.names.map((_, i) => Number($(`slider${i}`).value));
    q.forEach((v, i) => { $(`slider-v${i}`).textContent = v.toFixed(3); });
    send({ type: 'set_joints', q });
  });
}

function buildJoints(names, limits) {
  const form = $('move-joints'), sl = $('sliders');
  form.replaceChildren(); sl.replaceChildren();
  names.forEach((name, i) => {
    const [lo, hi] = limits[i] || [null, null];
    const label = document.createElement('label');
    label.textContent = name;
    const input = document.createElement('input');
    Object.assign(input, { type: 'number', id: `move-q${i}`, step: '0.05', value: '0' });
    const range = document.createElement('span');
    range.textContent = lo === null ? '' : `[${lo.toFixed(2)}, ${hi.toFixed(2)}]`;
    form.append(label, input, range);
    const l2 = document.createElement('label');
    l2.textContent = name;
    const s = document.createElement('input');
    const a = lo === null ? -Math.PI : lo, b = hi === null ? Math.PI : hi;
    Object.assign(s, { type: 'range', id: `slider${i}`, min: a, max: b, step: (b - a) / 1000, value: Math.min(Math.max(0, a), b) });
    s.addEventListener('input', sendSliders);
    const v = document.createElement('span');
    v.id = `slider-v${i}`;
    v.textContent = Number(s.value).toFixed(3);
    sl.append(l2, s, v);
  });
}

// ---- the event stream ----
function setLink(connected, text) {
  page.connected = connected;
  page.linkText = text;
  document.body.classList.toggle('disconnected', !connected);
  showHeader();
}

// The header's badge: the link, unless the device is e-stopped or faulted, which
// turns it (and the header) red with what happened.
function showHeader() {
  const m = page.latest;
  const latched = page.connected && m && m.flags.includes('estop_latched');
  const fault = page.connected && m && m.fault ? (m.fault_text || m.fault) : null;
  let text = page.linkText, cls = page.connected ? 'ok' : 'down';
  if (latched) { text = 'E-STOP LATCHED (clear to release)'; cls = 'estop'; }
  else if (fault) { text = `faulted: ${fault} (clear to release)`; cls = 'estop'; }
  const b = $('link');
  if (b.textContent !== text) b.textContent = text;
  b.className = `badge ${cls}`;
  document.body.classList.toggle('estopped', cls === 'estop');
}

function onHello(m) {
  page.source = m.source;
  page.names = m.joint_names;
  page.limits = m.limits;
  document.body.classList.toggle('viewer', m.source === 'viewer');
  $('sliders-box').hidden = m.source !== 'viewer';
  $('source').textContent = m.device
    ? `${m.device.firmware} on ${m.device.board} · ${m.device.port} · ${m.device.tick_hz} Hz`
    : `viewer · ${m.urdf}`;
  if (m.source === 'viewer') setLink(true, 'viewer (no device)');
  buildJoints(m.joint_names, m.limits);
  // The joint move form starts at the arm's position (the next state fills it): a
  // click on "move" without an edit then goes nowhere, not to all zeros.
  page.formFromState = m.source !== 'viewer';
  plots.q.setNames(m.joint_names);
  plots.qd.setNames(m.joint_names);
  if (arm) arm.setDof(m.joint_names.length);
}

const fmt = (v, d = 4) => (v === null || v === undefined) ? '–' : Number(v).toFixed(d);
function stateRows(m) {
  const rows = [
    ['mode', m.mode_text || m.mode], ['fault', m.fault_text || m.fault || 'none'], ['flags', m.flags.join(', ') || '–'],
    ['time', `${m.time_s.toFixed(2)} s (tick ${m.tick})`],
    ['joints', m.positions.map(v => v.toFixed(3)).join(' ')],
    ['velocities', m.velocities.map(v => v.toFixed(3)).join(' ')],
    ['tool', m.tool_xyz ? `xyz ${m.tool_xyz.map(v => v.toFixed(4)).join(' ')} m · rpy ${m.tool_rpy.map(v => v.toFixed(3)).join(' ')} rad` : '–'],
    ['errors', `pos ${fmt(m.position_error)} m · ori ${fmt(m.orientation_error)} rad · joint ${fmt(m.joint_error)} · track ${fmt(m.tracking_error)}`],
    ['σ_min', fmt(m.sigma_min)],
  ];
  if (m.last_move) rows.push(['last move', `#${m.last_move[0]} ${m.last_move[1]}`]);
  if (m.counters) {
    const c = m.counters;
    rows.push(['counters', `frames ${c.frames_ok} · crc ${c.crc_errors} · truncated ${c.truncated} · undecodable ${c.undecodable} · tx dropped ${c.tx_dropped} · overruns ${c.loop_overruns}`]);
  }
  if (m.link) {
    const l = m.link;
    rows.push(['link', `telemetry ${l.telemetry} · lost ${l.telemetry_missed} · retries ${l.retries} · rtt ${l.rtt_ms === null ? '–' : l.rtt_ms.toFixed(2) + ' ms'} · reconnects ${l.reconnects}`]);
  }
  const body = $('state').tBodies[0];
  body.replaceChildren(...rows.map(([k, v]) => {
    const tr = document.createElement('tr');
    const a = document.createElement('td'), b = document.createElement('td');
    a.textContent = k; b.textContent = v;
    b.id = `state-${k.replace(/[^a-z]/g, '')}`;
    tr.append(a, b);
    return tr;
  }));
}

function onState(m) {
  page.latest = m;
  page.seqSeen++;
  page.rateN++;
  $('seq').textContent = String(m.seq);
  const latched = m.flags.includes('estop_latched');
  showHeader();
  if (page.formFromState && m.positions.length === page.names.length) {
    page.formFromState = false;
    m.positions.forEach((v, i) => { const e = $(`move-q${i}`); if (e) e.value = v.toFixed(4); });
  }
  if (latched && page.estopClickAt !== null && page.estopLatencyMs === null) {
    page.estopLatencyMs = performance.now() - page.estopClickAt;
    showEstop();
  }
  if (arm) arm.update(m.frames, m.target);
  if (page.recording) page.recording.push(csvRow(m));
  if (!$('pause').checked) {
    plots.q.push(m.time_s, m.positions);
    plots.qd.push(m.time_s, m.velocities);
    plots.track.push(m.time_s, [m.tracking_error, m.joint_error]);
    plots.pose.push(m.time_s, [m.position_error, m.orientation_error]);
    plots.sigma.push(m.time_s, [m.sigma_min]);
  }
}

// Plots at 20 Hz and the state table at 5 Hz: the page stays responsive (the e-stop
// is a click on this page) on a slow machine with a software-rendered 3D view.
let lastPlots = 0, lastTable = 0;
function frame() {
  const now = performance.now();
  if (!$('pause').checked && now - lastPlots >= 50) {
    lastPlots = now;
    const w = Number($('window').value);
    for (const p of Object.values(plots)) p.draw(w);
  }
  if (page.latest && now - lastTable >= 200) {
    lastTable = now;
    stateRows(page.latest);
  }
  if (now - page.rateT >= 1000) {
    $('rate').textContent = (page.rateN * 1000 / (now - page.rateT)).toFixed(0);
    page.rateT = now; page.rateN = 0;
  }
  requestAnimationFrame(frame);
}
requestAnimationFrame(frame);

function connect() {
  const es = new EventSource(`/events?token=${encodeURIComponent(TOKEN)}`);
  es.onmessage = ev => {
    const m = JSON.parse(ev.data);
    if (m.type === 'hello') onHello(m);
    else if (m.type === 'state') onState(m);
    else if (m.type === 'link') {
      setLink(m.connected, m.connected ? 'connected' : 'disconnected');
      log(m.message, !m.connected);
    }
  };
  es.onerror = () => {
    if (page.source !== null) setLink(false, 'disconnected (server)');
  };
}
connect();

// ---- CSV recording, in the browser ----
function csvHeader() {
  const n = page.names;
  return ['time_s', 'mode', ...n.map(x => `q_${x}`), ...n.map(x => `qd_${x}`),
    'position_error', 'orientation_error', 'joint_error', 'tracking_error', 'sigma_min'].join(',');
}
function csvRow(m) {
  const o = v => (v === null || v === undefined) ? '' : String(v);
  return [m.time_s, m.mode, ...m.positions, ...m.velocities,
    o(m.position_error), o(m.orientation_error), o(m.joint_error), o(m.tracking_error), o(m.sigma_min)].join(',');
}
$('record').addEventListener('click', () => {
  if (!page.recording) {
    page.recording = [];
    $('record').textContent = '■ stop and save';
    $('record-info').textContent = 'recording…';
    return;
  }
  const rows = page.recording;
  page.recording = null;
  $('record').textContent = '● record CSV';
  const blob = new Blob([csvHeader() + '\n' + rows.join('\n') + '\n'], { type: 'text/csv' });
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = `chasles-dashboard-${new Date().toISOString().replace(/[:.]/g, '-')}.csv`;
  a.click();
  $('record-info').textContent = `${rows.length} rows saved`;
  page.lastCsv = { rows: rows.length, header: csvHeader() };
});
