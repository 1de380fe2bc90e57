// uavsearch dashboard: plain JavaScript modules, no build step. The page
// routes in the browser (/, /runs/{id}, /experiments/{id}, /editor); the server
// answers those URLs with the same page, which loads this module. The map
// and the charts are drawn with canvas code of our own: the map is a heat
// image at grid resolution updated from the changed cells of each frame,
// with vector layers drawn over it.
//
// Modules: api.js (REST client, token), dom.js (element builder,
// navigation), stream.js (WebSocket client), cells.js (the frames' cell
// codec), colors.js, charts.js, map.js (the run's map), tiles.js (the
// base map), editor-map.js (the mission editor's map), and a module per view in views/
// (with views/delete.js, the delete buttons the views share).
import { initToken } from './api.js';
import { conn, main, navigate, setRouter } from './dom.js';
import { EditorView } from './views/editor.js';
import { ExperimentView } from './views/experiment.js';
import { Home } from './views/home.js';
import { RunView } from './views/run.js';

// What the browser tests read (the app's state, beside the canvas pixels).
window.uavsearch = { view: null, errors: [] };
window.addEventListener('error', (e) => window.uavsearch.errors.push(String(e.message)));

let current = null;
function route() {
  if (current && current.dispose) current.dispose();
  current = null;
  main.replaceChildren();
  conn.textContent = '';
  conn.className = 'conn';
  let m;
  if ((m = location.pathname.match(/^\/runs\/(\d+)$/))) current = new RunView(Number(m[1]));
  else if ((m = location.pathname.match(/^\/experiments\/(\d+)$/))) current = new ExperimentView(Number(m[1]));
  else if (location.pathname === '/editor') current = new EditorView();
  else current = new Home();
  window.uavsearch.view = current;
  main.focus();
}

initToken(route);
setRouter(route);
document.addEventListener('click', (e) => {
  const a = e.target.closest('a[data-link]');
  if (a && a.origin === location.origin && !e.ctrlKey && !e.metaKey) {
    e.preventDefault();
    navigate(a.pathname + a.search);
  }
});
window.addEventListener('popstate', route);
route();
