// The operator's dashboard: machine, prompts and the end-of-heating alarm, jobs, history.
import { Rpc } from './rpc.js';

const $ = (id) => document.getElementById(id);
const jobs = new Map();           // id -> job record (as job.list / job.get return it)
const progress = new Map();       // id -> last job.progress params
let status = null;                // last machine status
let prompt = null;                // the open operator prompt
let selected = null;              // job shown in the detail pane

const rpc = new Rpc(onNotification, onLink);
window.dashboard = { rpc, jobs, state: () => ({ status, prompt }) };  // for the HIL test and the console

// --- views ---------------------------------------------------------------------------------------
for (const tab of document.querySelectorAll('.tab')) {
  tab.addEventListener('click', () => {
    for (const t of document.querySelectorAll('.tab')) t.classList.toggle('active', t === tab);
    for (const v of document.querySelectorAll('.view')) v.hidden = v.id !== `view-${tab.dataset.view}`;
  });
}

function say(text) { $('message').textContent = text; }
async function act(promise) {
  try { return await promise; } catch (e) { say(e.message); return null; }
}

// --- connection ----------------------------------------------------------------------------------
async function onLink(up, why) {
  $('link').textContent = up ? 'thermoformd connected' : (why || 'thermoformd unreachable');
  $('link').className = `link ${up ? 'up' : 'down'}`;
  if (!up) return;
  say('');
  await act(rpc.call('events.subscribe', {}));
  const s = await act(rpc.call('machine.status'));
  if (s) showStatus(s);
  await showProfiles();
  const list = await act(rpc.call('job.list'));
  if (list) { jobs.clear(); for (const j of list.jobs) jobs.set(j.id, j); showJobs(); }
}

function onNotification(method, params) {
  const handlers = {
    'machine.state': () => showStatus(params),
    'job.state': async () => {
      const job = await act(rpc.call('job.get', { id: params.id }));
      if (job) { jobs.set(job.id, job); showJobs(); if (selected === job.id) showDetail(job); }
    },
    'job.progress': () => { progress.set(params.id, params); showJobs(); showCountdown(params); },
    'operator.prompt': () => showPrompt(params),
  };
  handlers[method]?.();
}

// --- machine -------------------------------------------------------------------------------------
const onOff = (v) => (v ? 'ON' : 'off');
function showStatus(s) {
  status = s;
  $('state').textContent = s.faulted ? 'FAULTED' : (s.job ? 'forming' : 'idle');
  $('step').textContent = s.step;
  $('machine-job').textContent = s.job || '-';
  $('heater').textContent = onOff(s.heater);
  $('heater').className = s.heater ? 'on' : '';
  $('pump').textContent = onOff(s.pump);
  $('heater-rb').textContent = onOff(s.inputs?.heater_on);
  $('pump-rb').textContent = onOff(s.inputs?.pump_on);
  $('clip').textContent = s.inputs?.clip_height_mm?.toFixed(1) ?? '-';
  $('container').textContent = s.inputs?.container_present ? 'in' : 'out';
  showSheetTemperature(s);
  $('heater-cap').textContent = s.heater_cap_seconds ?? '-';
  $('countdown').textContent = typeof s.remaining_seconds === 'number' ? s.remaining_seconds.toFixed(0) : '-';
  $('fault').hidden = !s.faulted;
  $('fault-reason').textContent = s.fault_reason || '';
  if (s.prompt !== undefined) showPrompt(s.prompt);
  if (s.step !== 'transfer') stopAlarm();
}

// Only a device with a sheet sensor reports it (inputs.sheet_temperature_c); a temperature change alone
// sends no machine.state, so the page reads the status every 2 s for it.
function showSheetTemperature(s) {
  const t = s.inputs?.sheet_temperature_c;
  $('sheet-temp').textContent = typeof t === 'number' ? `${t.toFixed(1)} °C` : 'n/a';
}
setInterval(async () => {
  if (!$('link').classList.contains('up')) return;
  try { showSheetTemperature(await rpc.call('machine.status')); } catch (e) { /* the link handler says it */ }
}, 2000);

function showCountdown(p) {
  if (typeof p.remaining_seconds === 'number') $('countdown').textContent = p.remaining_seconds.toFixed(0);
  if (p.phase === 'transfer' && typeof p.remaining_seconds === 'number') {
    $('alarm-countdown').textContent = p.remaining_seconds.toFixed(0);
  }
}

// --- prompts and the alarm -----------------------------------------------------------------------
let deadlineTimer = null;
function showPrompt(p) {
  prompt = p || null;
  clearInterval(deadlineTimer);
  $('prompt').hidden = !prompt;
  $('confirm-sheet_loaded').hidden = prompt?.step !== 'sheet_loaded';
  $('confirm-removed').hidden = prompt?.step !== 'removed';
  if (!prompt) return;
  $('prompt-text').textContent = prompt.text || prompt.step;
  const end = prompt.deadline_unix_ms ?? (prompt.deadline_seconds ? Date.now() + prompt.deadline_seconds * 1000 : null);
  const tick = () => {
    const left = end ? Math.max(0, (end - Date.now()) / 1000) : null;
    $('prompt-deadline').textContent = left === null ? 'none' : `${left.toFixed(0)} s`;
    if (prompt.step === 'transfer' && left !== null) $('alarm-countdown').textContent = left.toFixed(0);
  };
  tick();
  deadlineTimer = setInterval(tick, 250);
  if (prompt.step === 'transfer') startAlarm();
}

let audio = null;
let beeping = null;
function startAlarm() {
  const fresh = $('alarm').hidden;
  $('alarm').hidden = false;
  document.title = 'HEATING DONE: load the model';
  if (!beeping) {
    try {
      audio ??= new AudioContext();
      const beep = () => {
        const osc = audio.createOscillator();
        const gain = audio.createGain();
        osc.frequency.value = 880;
        gain.gain.value = 0.3;
        osc.connect(gain).connect(audio.destination);
        osc.start();
        osc.stop(audio.currentTime + 0.25);
      };
      beep();
      beeping = setInterval(beep, 600);
    } catch (e) { /* no audio device: the banner still shows */ }
  }
  if (fresh && 'Notification' in window && Notification.permission === 'granted') {
    new Notification('Heating done', { body: 'Raise the clip and load the model now', requireInteraction: true });
  }
}
function stopAlarm() {
  $('alarm').hidden = true;
  document.title = 'thermoform: machine';
  clearInterval(beeping);
  beeping = null;
}
$('alarm-mute').addEventListener('click', () => { clearInterval(beeping); beeping = null; });

// The browser allows sound and notifications only after a gesture: ask on the first click.
document.addEventListener('click', () => {
  if ('Notification' in window && Notification.permission === 'default') Notification.requestPermission();
  if (!audio) { try { audio = new AudioContext(); } catch (e) { /* none */ } }
}, { once: true });

$('estop').addEventListener('click', async () => {
  const s = await act(rpc.call('machine.estop'));
  if (s) showStatus(s);
});
$('reset').addEventListener('click', async () => {
  const s = await act(rpc.call('machine.reset'));
  if (s) showStatus(s);
});
for (const step of ['sheet_loaded', 'removed']) {
  $(`confirm-${step}`).addEventListener('click', async () => {
    if (!prompt) return;
    const r = await act(rpc.call('operator.confirm', { id: prompt.id, step }));
    if (r) showPrompt(null);
  });
}

// --- profiles ------------------------------------------------------------------------------------
// The material and machine choices are the daemon's (profiles.list), with the numbers they differ by.
const profiles = { materials: new Map(), machines: new Map() };
const materialInfo = (m) => `${m.thickness_mm.toFixed(2)} mm sheet, heat ${m.heat_seconds.toFixed(0)} s, transfer ≤ ${m.transfer_limit_seconds.toFixed(0)} s`;
const machineInfo = (m) => `working area ${m.working_area_x_mm.toFixed(0)} × ${m.working_area_y_mm.toFixed(0)} mm, draw ≤ ${m.max_draw_depth_mm.toFixed(0)} mm`;
function fillChoices(select, entries, describe) {
  const keep = select.value;
  select.replaceChildren(...entries.map((e) => {
    const option = document.createElement('option');
    option.value = e.name;
    option.textContent = e.name;
    option.title = describe(e);
    return option;
  }));
  if (entries.some((e) => e.name === keep)) select.value = keep;
}
function showProfileInfo() {
  const m = profiles.materials.get($('material').value);
  const k = profiles.machines.get($('machine').value);
  $('material-info').textContent = m ? materialInfo(m) : '';
  $('machine-info').textContent = k ? machineInfo(k) : '';
}
async function showProfiles() {
  const list = await act(rpc.call('profiles.list'));
  if (!list) return;
  profiles.materials = new Map(list.materials.map((m) => [m.name, m]));
  profiles.machines = new Map(list.machines.map((m) => [m.name, m]));
  fillChoices($('material'), list.materials, materialInfo);
  fillChoices($('machine'), list.machines, machineInfo);
  $('profile-problems').textContent = list.problems.map((p) => `not loadable: ${p.message}`).join('; ');
  showProfileInfo();
}
$('material').addEventListener('change', showProfileInfo);
$('machine').addEventListener('change', showProfileInfo);

// --- jobs ----------------------------------------------------------------------------------------
// Uploads go to one folder per submission (the first file makes it, the others join it with ?folder=).
async function upload(file, folder) {
  const query = `name=${encodeURIComponent(file.name)}${folder ? `&folder=${folder}` : ''}`;
  const response = await fetch(`/api/upload?${query}`, { method: 'POST', body: file });
  if (!response.ok) throw new Error(`${file.name}: ${(await response.text()).trim()}`);
  return response.json();
}
// An upload the daemon did not take is removed at once (the bridge checks that no job uses it).
async function dropUpload(folder) {
  if (folder) await fetch(`/api/uploads/${folder}`, { method: 'DELETE' }).catch(() => {});
}
const oneLine = (text) => String(text).replace(/\s+/g, ' ').trim();

async function submitJob(job, baseDir, folder) {
  try {
    const record = await rpc.call('job.submit', baseDir ? { job, base_dir: baseDir } : { job });
    jobs.set(record.id, record);
    showJobs();
    return record;
  } catch (e) {
    await dropUpload(folder);
    throw e;
  }
}

$('submit-form').addEventListener('submit', async (event) => {
  event.preventDefault();
  $('submit-status').textContent = 'uploading...';
  let folder = null;
  try {
    const model = await upload($('model-file').files[0]);
    folder = model.folder;
    const job = { model: model.path, material: $('material').value, machine: $('machine').value };
    if ($('texture-file').files[0]) job.texture = (await upload($('texture-file').files[0], folder)).path;
    if ($('job-name').value) job.name = $('job-name').value;
    const record = await submitJob(job, null, folder);
    $('submit-status').textContent = `submitted ${record.id}`;
  } catch (e) {
    $('submit-status').textContent = oneLine(e.message);
  }
});

// A job file (docs/jobs.md) with the files it names beside it: its relative paths resolve against the
// upload folder, and the daemon validates it as any other job; its error is shown as it says it.
$('jobfile-form').addEventListener('submit', async (event) => {
  event.preventDefault();
  const files = [...$('job-file').files];
  const jobFiles = files.filter((f) => f.name.toLowerCase().endsWith('.json'));
  const say = (text) => { $('jobfile-status').textContent = oneLine(text); };
  if (jobFiles.length !== 1) { say('choose one job file (.json) and the files it names'); return; }
  const jobFile = jobFiles[0];
  let job;
  try {
    job = JSON.parse(await jobFile.text());
  } catch (e) {
    say(`${jobFile.name}: not JSON: ${e.message}`);
    return;
  }
  say('uploading...');
  let folder = null;
  try {
    const stored = await upload(jobFile);
    folder = stored.folder;
    for (const f of files.filter((f) => f !== jobFile)) await upload(f, folder);
    const baseDir = stored.path.slice(0, stored.path.lastIndexOf('/'));
    const record = await submitJob(job, baseDir, folder);
    say(`submitted ${record.id} from ${jobFile.name}`);
    // A job that names nothing in the folder (absolute paths) leaves only the job file there.
    if (!['model', 'texture', 'vents_file'].some((k) => record.job?.[k]?.startsWith(`${baseDir}/`))) await dropUpload(folder);
  } catch (e) {
    say(`${jobFile.name}: ${e.message}`);
  }
});

function showJobs() {
  const body = $('jobs').tBodies[0];
  body.replaceChildren();
  for (const job of jobs.values()) {
    const row = body.insertRow();
    row.dataset.job = job.id;
    row.classList.toggle('selected', job.id === selected);
    row.insertCell().textContent = job.id;
    row.insertCell().textContent = job.job?.name || job.job?.model?.split('/').pop() || '';
    const state = row.insertCell();
    state.className = 'state';
    state.textContent = job.state;
    const p = progress.get(job.id);
    const cell = row.insertCell();
    if (job.state === 'planning') {
      const bar = document.createElement('progress');
      bar.max = 1;
      bar.value = p?.phase === 'planning' ? p.fraction : (job.progress ?? 0);
      cell.append(bar, ` ${p?.message ?? ''}`);
    } else if (job.state === 'forming' && p) {
      cell.textContent = `${p.phase} ${p.remaining_seconds?.toFixed(0) ?? ''} s`;
    }
    const actions = row.insertCell();
    if (job.state === 'planned') {
      const form = document.createElement('button');
      form.textContent = 'Form';
      form.className = 'form-job';
      form.addEventListener('click', async (e) => {
        e.stopPropagation();
        if (await act(rpc.call('job.form', { id: job.id }))) document.querySelector('[data-view=machine]').click();
      });
      actions.append(form);
    }
    if (!['done', 'failed', 'cancelled', 'interrupted'].includes(job.state)) {
      const cancel = document.createElement('button');
      cancel.textContent = 'Cancel';
      cancel.addEventListener('click', (e) => { e.stopPropagation(); act(rpc.call('job.cancel', { id: job.id })); });
      actions.append(cancel);
    }
    row.addEventListener('click', async () => {
      selected = job.id;
      const full = await act(rpc.call('job.get', { id: job.id }));
      if (full) { jobs.set(full.id, full); showDetail(full); showJobs(); }
    });
  }
  showHistory();
}

const pictures = { pattern_png: 'pattern', stretch_map: 'stretch map', vents_preview: 'vents',
  preview: 'preview', kit_assembly: 'kit' };
const downloads = { pattern_pdf: 'pattern.pdf', vented_model: 'vented_model.stl', kit_3mf: 'kit.3mf',
  kit_plate: 'plate.stl', kit_spacer: 'spacer.stl', summary: 'summary.json' };

async function showDetail(job) {
  $('job-detail').hidden = false;
  $('detail-id').textContent = `${job.id}: ${job.state}`;
  $('detail-reason').textContent = job.reason || '';
  const outputs = job.outputs || {};
  const url = (key) => `/api/jobs/${encodeURIComponent(job.id)}/outputs/${key}`;
  $('pictures').replaceChildren(...Object.entries(pictures).filter(([k]) => outputs[k]).map(([k, label]) => {
    const figure = document.createElement('figure');
    const img = document.createElement('img');
    img.src = url(k);
    img.alt = label;
    const caption = document.createElement('figcaption');
    caption.textContent = label;
    figure.append(img, caption);
    return figure;
  }));
  $('downloads').replaceChildren(...Object.entries(downloads).filter(([k]) => outputs[k]).map(([k, label]) => {
    const a = document.createElement('a');
    a.href = url(k);
    a.download = label;
    a.textContent = `download ${label}`;
    a.style.marginRight = '1rem';
    return a;
  }));
  $('viewer').hidden = !outputs.formed_glb;
  if (outputs.formed_glb) {
    const info = await (await fetch('/api/info')).json();
    if (info.three) (await import('./viewer.js')).showGlb($('viewer'), url('formed_glb'));
  }
}

// --- history -------------------------------------------------------------------------------------
const finished = () => [...jobs.values()].filter((j) => ['done', 'failed', 'cancelled', 'interrupted'].includes(j.state));
const time = (ms) => (ms ? new Date(ms).toISOString().replace('T', ' ').slice(0, 19) : '');
function showHistory() {
  const body = $('history').tBodies[0];
  body.replaceChildren();
  for (const job of finished()) {
    const row = body.insertRow();
    for (const v of [job.id, job.job?.name || '', job.state, time(job.created_unix_ms), time(job.updated_unix_ms),
      job.heater_on_seconds?.toFixed(1) ?? '', job.reason || '']) row.insertCell().textContent = v;
  }
}
$('export-csv').addEventListener('click', () => {
  const quote = (v) => `"${String(v).replaceAll('"', '""')}"`;
  const lines = [['id', 'name', 'outcome', 'created_utc', 'finished_utc', 'heater_on_seconds', 'reason']];
  for (const job of finished()) {
    lines.push([job.id, job.job?.name || '', job.state, time(job.created_unix_ms), time(job.updated_unix_ms),
      job.heater_on_seconds?.toFixed(1) ?? '', job.reason || '']);
  }
  const blob = new Blob([lines.map((l) => l.map(quote).join(',')).join('\n') + '\n'], { type: 'text/csv' });
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = 'thermoform-history.csv';
  a.click();
});
