// Delete buttons: each asks for a confirmation, sends DELETE, and shows the
// API's refusal (409 while a run or an experiment is queued or running, or
// while runs use a mission) in the view's message line. A mission that runs
// use may then be deleted with them (`?cascade=true`) after a second
// confirmation.
import { api, errorText } from '../api.js';
import { h } from '../dom.js';

// `what`: 'run #3'; `path`: '/api/runs/3'; `msg`: the message element;
// `onDeleted()`: what the view does once it is gone; `cascade`: offer to
// delete what uses it (a mission's runs) when the API says so.
export function deleteButton({ what, path, msg, onDeleted, cascade = false, small = false, id }) {
  const run = async () => {
    if (!confirm(`Delete ${what}? This cannot be undone.`)) return;
    try {
      await api('DELETE', path);
    } catch (e) {
      const inUse = cascade && e.status === 409 && e.message.includes('cascade=true');
      if (!inUse || !confirm(`${e.message}\n\nDelete ${what} together with its runs?`)) {
        refused(msg, e);
        return;
      }
      try { await api('DELETE', `${path}?cascade=true`); } catch (e2) { refused(msg, e2); return; }
    }
    msg.textContent = `${what} deleted.`;
    msg.className = 'msg okmsg';
    onDeleted();
  };
  return h('button', {
    type: 'button', class: `danger${small ? ' small' : ''}`, id, 'data-delete': path,
    'aria-label': `Delete ${what}`, onclick: run,
  }, 'Delete');
}

function refused(msg, e) {
  msg.textContent = `Not deleted: ${errorText(e)}`;
  msg.className = 'msg error';
}
