// The page's fixed elements, the element builder and in-app navigation.

export const main = document.getElementById('main');
export const conn = document.getElementById('conn');

// h('div', { class: 'x', onclick: f, hidden: true }, child, [children], 'text')
export function h(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (v !== false && v !== null && v !== undefined) e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c !== null && c !== undefined) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

// The router (main.js) registers itself here, so that views can navigate
// without importing it.
let router = () => {};
export function setRouter(f) { router = f; }

export function navigate(path) {
  history.pushState({}, '', path);
  router();
}
