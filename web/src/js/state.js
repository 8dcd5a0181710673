// What the views share: the team database's lists and the current picks (values SI, as the API
// gives them), and a small change notification.

export const state = {
  quantities: new Map(), // name -> {name, unit, definition}
  setups: [],
  tracks: [],
  adjustables: [],
  vehicleId: null,
  setupId: null,
  compareId: null,
  trackId: null,
  trimsA: null, // trims of the setup at the track's conditions
  trimsB: null, // of the comparison setup
};

export function setupById(id) {
  return state.setups.find((s) => s.id === id) ?? null;
}

export function currentTrack() {
  return state.tracks.find((t) => t.id === state.trackId) ?? null;
}

// fn(what): 'setups', 'setup', 'track', 'trim', 'tab:<tab id>'.
const listeners = [];
export function onChange(fn) {
  listeners.push(fn);
}

export function changed(what) {
  for (const fn of listeners) fn(what);
}

export function setStatus(text) {
  document.getElementById('status').textContent = text;
}
