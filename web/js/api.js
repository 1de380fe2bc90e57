// The REST client: the API token (kept in localStorage), fetch with it,
// and the server's JSON errors as ApiError.
import { conn } from './dom.js';

const tokenInput = document.getElementById('token');

// Fills the token field from storage; `onChange` runs after the user edits it.
export function initToken(onChange) {
  tokenInput.value = localStorage.getItem('uavsearch.token') || '';
  tokenInput.addEventListener('change', () => {
    localStorage.setItem('uavsearch.token', tokenInput.value.trim());
    onChange();
  });
}

export function token() { return tokenInput.value.trim(); }

export class ApiError extends Error {
  constructor(status, body) {
    super((body && body.error) || `HTTP ${status}`);
    this.status = status;
    this.field = body && body.field;
  }
}

// `body`: an object (sent as JSON), or a string or bytes (an ArrayBuffer
// or a Blob) sent as they are, as `contentType` (default JSON).
export async function api(method, path, body, contentType = 'application/json') {
  const headers = {};
  if (token()) headers.Authorization = `Bearer ${token()}`;
  if (body !== undefined) headers['Content-Type'] = contentType;
  const raw = typeof body === 'string' || body instanceof ArrayBuffer || body instanceof Blob;
  const r = await fetch(path, {
    method,
    headers,
    body: body === undefined ? undefined : (raw ? body : JSON.stringify(body)),
  });
  const text = await r.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch (_) { data = null; }
  if (!r.ok) {
    if (r.status === 401) conn.textContent = 'This server needs an API token (top right).';
    throw new ApiError(r.status, data);
  }
  return data;
}

export function errorText(e) { return e.field ? `${e.field}: ${e.message}` : e.message; }
