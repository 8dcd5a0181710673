// Optimisation at the track's conditions: choose adjustables (with bounds), targets, limits and
// holds, run
// POST /tracks/{id}/optimize, read before -> after with each change in workshop terms (the server's
// "workshop" strings), and save the settable result as a new setup whose parent is the base.

import { api } from './api.js';
import { showProblem, clearProblems } from './problems.js';
import { displayUnit, formatNumber, formatInput, toDisplay, fromDisplay, humanPath } from './units.js';
import { quantityLabel } from './trim.js';
import { state as appState, setupById, currentTrack, onChange, setStatus } from './state.js';
import { $, el } from './dom.js';

// From the page: reload the setups (selecting one) and trim again.
let page = { reloadSetups: async () => {}, runTrim: async () => {} };

// Adjustables ticked by default: what a pit crew changes first.
const DEFAULT_ON = ['fork.spring.preload', 'shock.spring.preload', 'fork.offset_z'];

const STATUS_WORDS = {
  optimal: 'targets reached',
  targets_unreachable: 'targets not all reachable: the closest setup',
  constraints_infeasible: 'the constraints cannot all be met',
  trim_failed: 'a trim failed',
  time_limit: 'stopped at the time limit',
  iteration_limit: 'stopped at the iteration limit',
};

let last = null; // {request, result, setupId, trackId}
let rows = { independents: [], targets: [], constraints: [], holds: [] };

// An input showing `si` in its display unit, rounded for reading; while it is not edited, the
// request gets the exact SI value back (siOf), so a target of 0.42 rad stays 0.42 rad.
function numberInput(id, si, unit, name, label, extra = {}) {
  const shown = si === null || si === undefined ? '' : formatInput(Number(toDisplay(si, unit, name).toPrecision(5)));
  const input = el('input', { id, type: 'number', step: 'any', value: shown, 'aria-label': label, class: 'num', ...extra });
  input.dataset.shown = shown;
  if (shown !== '') input.dataset.si = String(si);
  return input;
}
function siOf(input, unit, name) {
  if (input.dataset.si !== undefined && input.value === input.dataset.shown) return Number(input.dataset.si);
  return input.value.trim() === '' ? NaN : fromDisplay(Number(input.value), unit, name);
}

function currentValue(adj) {
  const values = setupById(appState.setupId)?.values ?? {};
  return values[adj.path] ?? adj.value;
}

function buildIndependents() {
  const table = $('opt-independents-table');
  table.replaceChildren();
  table.append(el('thead', {}, el('tr', {},
    el('th', { scope: 'col', text: 'change' }), el('th', { scope: 'col', text: 'adjustable' }),
    el('th', { scope: 'col', text: 'now' }), el('th', { scope: 'col', text: 'min' }), el('th', { scope: 'col', text: 'max' }),
    el('th', { scope: 'col', text: 'unit' }))));
  const body = el('tbody');
  rows.independents = appState.adjustables.map((a, i) => {
    const du = displayUnit(a.unit, a.path);
    const label = a.label || humanPath(a.path);
    const shown = (v) => formatInput(toDisplay(v, a.unit, a.path));
    const on = el('input', { type: 'checkbox', id: `opt-ind-${i}`, checked: DEFAULT_ON.includes(a.path), 'data-path': a.path });
    const min = numberInput(`opt-ind-${i}-min`, a.min, a.unit, a.path, `${label}, lowest [${du.unit}]`);
    const max = numberInput(`opt-ind-${i}-max`, a.max, a.unit, a.path, `${label}, highest [${du.unit}]`);
    const grid = a.values ? `catalogue ${a.values.map(shown).join(', ')}` : a.step ? `step ${shown(a.step)}` : 'continuous';
    const labelCell = el('td', {}, el('label', { for: `opt-ind-${i}`, text: label }), el('span', { class: 'hint', text: grid }));
    body.append(el('tr', { 'data-path': a.path },
      el('td', {}, on), labelCell,
      el('td', { class: 'now', text: shown(currentValue(a)) }),
      el('td', {}, min), el('td', {}, max), el('td', { class: 'unit', text: du.unit === 'count' ? '' : du.unit })));
    return { adj: a, on, min, max, labelCell };
  });
  table.append(body);
}

function targetRow(t, i) {
  const track = currentTrack();
  const quantityNames = [...appState.quantities.keys()];
  const q = appState.quantities.get(t.quantity);
  const unitSpan = el('span', { class: 'unit', text: displayUnit(q?.unit, t.quantity).unit });
  const on = el('input', { type: 'checkbox', id: `opt-tg-${i}`, checked: true, 'aria-label': 'use this target' });
  const cond = el('select', { id: `opt-tg-${i}-cond`, 'aria-label': 'condition' });
  for (const c of track?.conditions ?? []) cond.append(new Option(c.name, c.name));
  cond.value = t.condition;
  const qty = el('select', { id: `opt-tg-${i}-qty`, 'aria-label': 'quantity' });
  for (const n of quantityNames) qty.append(new Option(quantityLabel(n), n));
  qty.value = t.quantity;
  const value = numberInput(`opt-tg-${i}-value`, t.value, q?.unit, t.quantity, 'target value');
  const tol = numberInput(`opt-tg-${i}-tol`, t.tolerance || null, q?.unit, t.quantity, 'tolerance, ±', { placeholder: 'exact' });
  // The value is shown in the quantity's display unit; a new quantity converts it anew.
  let shownUnit = q?.unit;
  qty.addEventListener('change', () => {
    const nq = appState.quantities.get(qty.value);
    const si = siOf(value, shownUnit, t.quantity);
    shownUnit = nq?.unit;
    unitSpan.textContent = displayUnit(nq?.unit, qty.value).unit;
    if (Number.isFinite(si)) {
      value.value = value.dataset.shown = formatInput(Number(toDisplay(si, nq?.unit, qty.value).toPrecision(5)));
      value.dataset.si = String(si);
    }
  });
  const remove = el('button', { type: 'button', class: 'small', 'aria-label': `remove target ${i + 1}`, text: 'remove' });
  const tr = el('tr', {}, el('td', {}, on), el('td', {}, cond), el('td', {}, qty), el('td', {}, value), el('td', {}, unitSpan), el('td', {}, tol), el('td', {}, remove));
  const row = { on, cond, qty, value, tol, tr };
  remove.addEventListener('click', () => {
    rows.targets = rows.targets.filter((r) => r !== row);
    tr.remove();
  });
  return row;
}

function buildTargets() {
  const table = $('opt-targets-table');
  table.replaceChildren();
  table.append(el('thead', {}, el('tr', {},
    el('th', { scope: 'col', text: 'use' }), el('th', { scope: 'col', text: 'condition' }), el('th', { scope: 'col', text: 'quantity' }),
    el('th', { scope: 'col', text: 'target' }), el('th', { scope: 'col', text: 'unit' }), el('th', { scope: 'col', text: '± tolerance' }),
    el('th', { scope: 'col', text: '' }))));
  const body = el('tbody', { id: 'opt-targets-body' });
  const targets = currentTrack()?.targets ?? [];
  rows.targets = targets.map((t, i) => targetRow(t, i));
  for (const r of rows.targets) body.append(r.tr);
  table.append(body);
}

function addTarget() {
  const track = currentTrack();
  const c = track?.conditions?.[0]?.name ?? '';
  const row = targetRow({ condition: c, quantity: 'normal_trail', value: 0.09 }, rows.targets.length + Date.now() % 1000);
  rows.targets.push(row);
  $('opt-targets-body').append(row.tr);
  row.value.focus();
}

// A limit (constraint: the quantity within [min, max], either end may be open) or a hold (the
// quantity kept at its value before the change) at one of the track's conditions.
function limitRow(kind, c, i) {
  const id = `opt-${kind}-${i}`;
  const track = currentTrack();
  const q = appState.quantities.get(c.quantity);
  const unitSpan = el('span', { class: 'unit', text: displayUnit(q?.unit, c.quantity).unit });
  const on = el('input', { type: 'checkbox', id, checked: true, 'aria-label': kind === 'limit' ? 'use this limit' : 'use this hold' });
  const cond = el('select', { id: `${id}-cond`, 'aria-label': 'condition' });
  for (const tc of track?.conditions ?? []) cond.append(new Option(tc.name, tc.name));
  cond.value = c.condition;
  const qty = el('select', { id: `${id}-qty`, 'aria-label': 'quantity' });
  for (const n of appState.quantities.keys()) qty.append(new Option(quantityLabel(n), n));
  qty.value = c.quantity;
  const cells = [el('td', {}, on), el('td', {}, cond), el('td', {}, qty)];
  const row = { on, cond, qty, unit: q?.unit };
  if (kind === 'limit') {
    row.min = numberInput(`${id}-min`, Number.isFinite(c.min) ? c.min : null, q?.unit, c.quantity, 'lowest allowed', { placeholder: 'none' });
    row.max = numberInput(`${id}-max`, Number.isFinite(c.max) ? c.max : null, q?.unit, c.quantity, 'highest allowed', { placeholder: 'none' });
    cells.push(el('td', {}, row.min), el('td', {}, row.max), el('td', {}, unitSpan));
    qty.addEventListener('change', () => {
      const nq = appState.quantities.get(qty.value);
      for (const box of [row.min, row.max]) {
        const si = siOf(box, row.unit, qty.value);
        if (!Number.isFinite(si)) continue;
        box.value = box.dataset.shown = formatInput(Number(toDisplay(si, nq?.unit, qty.value).toPrecision(5)));
        box.dataset.si = String(si);
      }
      row.unit = nq?.unit;
      unitSpan.textContent = displayUnit(nq?.unit, qty.value).unit;
    });
  }
  const remove = el('button', { type: 'button', class: 'small', 'aria-label': `remove ${kind} ${i + 1}`, text: 'remove' });
  cells.push(el('td', {}, remove));
  row.tr = el('tr', {}, ...cells);
  const list = kind === 'limit' ? 'constraints' : 'holds';
  remove.addEventListener('click', () => {
    rows[list] = rows[list].filter((r) => r !== row);
    row.tr.remove();
  });
  return row;
}

function buildLimits() {
  const build = (kind, tableId, items, heads) => {
    const table = $(tableId);
    table.replaceChildren(el('thead', {}, el('tr', {}, ...heads.map((h) => el('th', { scope: 'col', text: h })))));
    const body = el('tbody', { id: `${tableId}-body` });
    const built = items.map((c, i) => limitRow(kind, c, i));
    for (const r of built) body.append(r.tr);
    table.append(body);
    return built;
  };
  rows.constraints = build('limit', 'opt-limits-table', currentTrack()?.constraints ?? [],
    ['use', 'condition', 'quantity', 'lowest', 'highest', 'unit', '']);
  rows.holds = build('hold', 'opt-holds-table', [], ['use', 'condition', 'quantity', '']);
}

function addLimit(kind) {
  const c = currentTrack()?.conditions?.[0]?.name ?? '';
  const row = limitRow(kind, { condition: c, quantity: 'front_travel' }, (kind === 'limit' ? rows.constraints : rows.holds).length + Date.now() % 1000);
  (kind === 'limit' ? rows.constraints : rows.holds).push(row);
  $(kind === 'limit' ? 'opt-limits-table-body' : 'opt-holds-table-body').append(row.tr);
  (row.max ?? row.qty).focus();
}

// The request (SI) and, for the error display, which input each pointer names.
function buildRequest() {
  const fields = new Map();
  const independents = [];
  for (const r of rows.independents) {
    if (!r.on.checked) continue;
    const k = independents.length;
    const { path, unit } = r.adj;
    independents.push({ path, min: siOf(r.min, unit, path), max: siOf(r.max, unit, path) });
    fields.set(`/independents/${k}`, { fields: [r.min, r.max], host: r.labelCell }).set(`/independents/${k}/min`, r.min).set(`/independents/${k}/max`, r.max)
      .set(`/independents/${k}/path`, r.on);
  }
  const targets = [];
  for (const r of rows.targets) {
    if (!r.on.checked) continue;
    const k = targets.length;
    const q = appState.quantities.get(r.qty.value);
    const t = { condition: r.cond.value, quantity: r.qty.value, value: siOf(r.value, q?.unit, r.qty.value) };
    if (r.tol.value.trim() !== '') t.tolerance = siOf(r.tol, q?.unit, r.qty.value);
    targets.push(t);
    fields.set(`/targets/${k}`, r.value).set(`/targets/${k}/value`, r.value).set(`/targets/${k}/condition`, r.cond)
      .set(`/targets/${k}/quantity`, r.qty).set(`/targets/${k}/tolerance`, r.tol);
  }
  const constraints = [];
  for (const r of rows.constraints) {
    if (!r.on.checked) continue;
    const k = constraints.length;
    const c = { condition: r.cond.value, quantity: r.qty.value };
    if (r.min.value.trim() !== '') c.min = siOf(r.min, r.unit, r.qty.value);
    if (r.max.value.trim() !== '') c.max = siOf(r.max, r.unit, r.qty.value);
    constraints.push(c);
    fields.set(`/constraints/${k}`, { fields: [r.min, r.max], host: r.max }).set(`/constraints/${k}/min`, r.min)
      .set(`/constraints/${k}/max`, r.max).set(`/constraints/${k}/condition`, r.cond).set(`/constraints/${k}/quantity`, r.qty);
  }
  const hold = [];
  for (const r of rows.holds) {
    if (!r.on.checked) continue;
    const k = hold.length;
    hold.push({ condition: r.cond.value, quantity: r.qty.value });
    fields.set(`/hold/${k}`, r.qty).set(`/hold/${k}/condition`, r.cond).set(`/hold/${k}/quantity`, r.qty);
  }
  fields.set('/independents', $('opt-independents-table')).set('/targets', $('opt-targets-table')).set('/time_limit', $('opt-time'))
    .set('/constraints', $('opt-limits-table')).set('/hold', $('opt-holds-table'));
  const request = { setup_id: appState.setupId, independents, targets, constraints, hold, time_limit: Number($('opt-time').value) };
  return { request, fields };
}

// The server's workshop wording; where it has none (teeth, rider mass), the setting itself.
function workshopWords(i, adj, unit, changed) {
  if (i.workshop) return i.workshop;
  if (!changed) return 'unchanged';
  const du = displayUnit(unit, i.path);
  const f = (v) => formatInput(Number(toDisplay(v, unit, i.path).toPrecision(4)));
  const what = adj?.label || humanPath(i.path);
  return `${what}: ${f(i.initial)} → ${f(i.settable)}${du.unit && du.unit !== 'count' ? ' ' + du.unit : ''}`;
}

function renderResult(result) {
  $('optimize-result').hidden = false;
  const byPath = new Map(appState.adjustables.map((a) => [a.path, a]));
  // The server's message gives the worst target in SI; the tables below give every one in
  // engineering units, so the page words that case itself.
  const message = result.status === 'targets_unreachable'
    ? 'the targets cannot all be reached within the bounds and limits; the closest reachable setup is given (the targets not met are marked below)'
    : result.message;
  $('opt-summary').textContent = `${STATUS_WORDS[result.status] ?? result.status} — ${message} ` +
    `(${result.iterations} Ipopt iterations, ${formatNumber(result.time * 1000, 0)} ms)`;
  $('opt-summary').dataset.status = result.status;

  const ch = $('opt-changes');
  ch.replaceChildren(el('caption', { text: 'What to change' }));
  ch.append(el('thead', {}, el('tr', {}, ...['adjustable', 'before', 'after', 'change', 'unit', 'in the workshop'].map((s) => el('th', { scope: 'col', text: s })))));
  const body = el('tbody');
  for (const i of result.independents) {
    const a = byPath.get(i.path);
    const unit = a?.unit ?? '1';
    const du = displayUnit(unit, i.path);
    const d = toDisplay(i.settable - i.initial, unit, i.path);
    const ds = formatNumber(d);
    const changed = Number(ds) !== 0;
    body.append(el('tr', { 'data-path': i.path, class: changed ? 'changed' : 'same' },
      el('th', { scope: 'row', text: a?.label || humanPath(i.path) }),
      el('td', { text: formatNumber(toDisplay(i.initial, unit, i.path)) }),
      el('td', { class: 'after', text: formatNumber(toDisplay(i.settable, unit, i.path)) }),
      el('td', { text: changed ? (d > 0 ? '+' : '') + ds : '0' }),
      el('td', { class: 'unit', text: du.unit === 'count' ? '' : du.unit }),
      el('td', { class: 'workshop', text: workshopWords(i, a, unit, changed) })));
  }
  ch.append(body);

  const ms = $('opt-measures');
  ms.replaceChildren(el('caption', { text: 'Targets and constraints at the track’s conditions' }));
  ms.append(el('thead', {}, el('tr', {}, ...['quantity', 'condition', 'before', 'after', 'goal', 'unit', ''].map((s) => el('th', { scope: 'col', text: s })))));
  const mb = el('tbody');
  const measure = (m, goal) => {
    const q = appState.quantities.get(m.quantity);
    const du = displayUnit(q?.unit, m.quantity);
    const f = (v) => formatNumber(toDisplay(v, q?.unit, m.quantity));
    mb.append(el('tr', { class: m.satisfied ? 'met' : 'unmet' },
      el('th', { scope: 'row', text: quantityLabel(m.quantity) }), el('td', { text: m.condition }),
      el('td', { text: f(m.initial) }), el('td', { class: 'after', text: f(m.achieved) }), el('td', { text: goal(f) }),
      el('td', { class: 'unit', text: du.unit }), el('td', { class: 'verdict', text: m.satisfied ? 'met' : 'not met' })));
  };
  for (const t of result.targets) measure(t, (f) => f(t.value));
  for (const c of result.constraints) measure(c, (f) => `${c.min !== undefined ? f(c.min) : ''} … ${c.max !== undefined ? f(c.max) : ''}`);
  for (const h of result.holds ?? []) measure(h, (f) => `held at ${f(h.initial)}`);
  ms.append(mb);

  renderEffects(result);
  renderSensitivities(result, byPath);

  const base = setupById(appState.setupId);
  $('save-name').value = `${base?.name ?? 'setup'} · ${currentTrack()?.name ?? 'track'} optimised`;
  $('save-notes').value = `optimised at ${currentTrack()?.name ?? 'the track'}: ${result.message}`;
  $('save-result').textContent = '';
  clearProblems($('save-form'), $('save-error'));
}

// What else the change does: the main trim quantities before -> after at every condition.
const EFFECTS = ['front_travel', 'rear_shock_travel', 'wheelbase', 'caster', 'normal_trail', 'squat_angle', 'pitch', 'front_load'];

function renderEffects(result) {
  const table = $('opt-effects');
  table.replaceChildren(el('caption', { text: 'The trims before → after (settable values) at the track’s conditions' }));
  const before = result.trims_before ?? [], after = result.trims_after ?? [];
  const head = el('tr', {}, el('th', { scope: 'col', text: 'quantity' }));
  for (const t of before) head.append(el('th', { scope: 'col', text: t.condition.name ?? '' }));
  head.append(el('th', { scope: 'col', text: 'unit' }));
  table.append(el('thead', {}, head));
  const body = el('tbody');
  for (const name of EFFECTS) {
    const q = appState.quantities.get(name);
    if (!q) continue;
    const du = displayUnit(q.unit, name);
    const tr = el('tr', { 'data-row': name }, el('th', { scope: 'row', text: quantityLabel(name) }));
    before.forEach((b, i) => {
      const a = after[i];
      if (b?.status !== 'ok' || a?.status !== 'ok') {
        tr.append(el('td', { class: 'failed', text: a?.status === 'ok' ? 'no trim before' : 'no trim after' }));
        return;
      }
      const f = (t) => formatNumber(toDisplay(t.quantities[name], q.unit, name));
      const same = f(b) === f(a);
      tr.append(el('td', { class: same ? 'same' : '', text: same ? f(a) : `${f(b)} → ${f(a)}` }));
    });
    tr.append(el('td', { class: 'unit', text: du.unit }));
    body.append(tr);
  }
  table.append(body);
}

// d(target)/d(adjustable) at the optimum, per display unit of each: "+1 N of fork preload gives
// +0.0117 mm of normal trail at T1 braking".
function renderSensitivities(result, byPath) {
  const table = $('opt-sensitivities');
  table.replaceChildren(el('caption', { text: 'Sensitivities at the optimum: one unit more of each adjustable, on each target' }));
  table.append(el('thead', {}, el('tr', {}, ...['adjustable', 'target', 'condition', 'change', 'unit'].map((s) => el('th', { scope: 'col', text: s })))));
  const body = el('tbody');
  for (const s of result.sensitivities ?? []) {
    const a = byPath.get(s.path);
    const pu = displayUnit(a?.unit ?? '1', s.path);
    const q = appState.quantities.get(s.quantity);
    const qu = displayUnit(q?.unit, s.quantity);
    const per = s.value * qu.factor / pu.factor;
    const text = Number.isFinite(per) ? (per > 0 ? '+' : '') + Number(per.toPrecision(3)) : '—';
    body.append(el('tr', { 'data-path': s.path, 'data-quantity': s.quantity, 'data-condition': s.condition },
      el('th', { scope: 'row', text: `+1 ${pu.unit && pu.unit !== 'count' ? pu.unit : 'unit'} of ${a?.label || humanPath(s.path)}` }),
      el('td', { text: quantityLabel(s.quantity) }), el('td', { text: s.condition }),
      el('td', { class: 'value', text }), el('td', { class: 'unit', text: qu.unit })));
  }
  table.append(body);
}

async function runOptimize() {
  const form = $('optimize-form');
  const summary = $('optimize-error');
  clearProblems(form, summary);
  const track = currentTrack();
  if (!track) return;
  const { request, fields } = buildRequest();
  $('run-optimize').disabled = true;
  setStatus('optimising…');
  try {
    const result = await api.optimize(track.id, request);
    last = { request, result, setupId: appState.setupId, trackId: track.id };
    renderResult(result);
    $('optimize-result').scrollIntoView({ block: 'start' });
    setStatus(`optimised in ${formatNumber(result.time * 1000, 0)} ms`);
  } catch (e) {
    $('optimize-result').hidden = true;
    showProblem(e, { root: form, summary, what: 'the optimisation', fieldFor: (p) => fields.get(p) ?? null });
    setStatus('the optimisation was refused');
  } finally {
    $('run-optimize').disabled = false;
  }
}

// The new setup: the base setup's values with the settable independents over them.
async function save() {
  const form = $('save-form');
  const summary = $('save-error');
  clearProblems(form, summary);
  if (!last) return;
  const base = setupById(last.setupId);
  const values = { ...(base?.values ?? {}) };
  for (const i of last.result.independents) values[i.path] = i.settable;
  const body = { name: $('save-name').value.trim(), notes: $('save-notes').value, parent_id: last.setupId, values };
  try {
    const saved = await api.post(`/vehicles/${appState.vehicleId}/setups`, body);
    appState.compareId = last.setupId;
    await page.reloadSetups(saved.id);
    await page.runTrim();
    $('save-result').textContent = `saved as setup ${saved.id} (“${saved.name}”, parent ${saved.parent_id}); it is now the current setup, compared with its parent`;
    $('save-result').dataset.savedId = String(saved.id);
  } catch (e) {
    showProblem(e, {
      root: form, summary, what: 'saving the setup',
      fieldFor: (p) => ({ '/name': $('save-name'), '/notes': $('save-notes') })[p] ?? (p.startsWith('/values') ? $('save-name') : null),
    });
  }
}

export function initOptimize(state, actions) {
  page = actions;
  $('optimize-form').addEventListener('submit', (e) => {
    e.preventDefault();
    runOptimize();
  });
  $('opt-add-target').addEventListener('click', addTarget);
  $('opt-add-limit').addEventListener('click', () => addLimit('limit'));
  $('opt-add-hold').addEventListener('click', () => addLimit('hold'));
  $('save-form').addEventListener('submit', (e) => {
    e.preventDefault();
    save();
  });
  onChange((what) => {
    if (what === 'track' || what === 'setups' || what === 'setup') {
      buildIndependents();
      if (what === 'track' || rows.targets.length === 0) buildTargets();
      if (what === 'track') buildLimits();
    }
  });
}
