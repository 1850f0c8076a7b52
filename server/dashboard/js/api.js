// The page's only way to the server: /v1 requests with the bearer token, problems
// (RFC 9457) as ApiError, and the token asked for once and kept for the tab.
const TOKEN_KEY = 'granudamp.token';

export class ApiError extends Error {
  constructor(status, problem) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
  }
  // The offending fields: [{pointer, parameter, detail}].
  get fieldErrors() { return this.problem.errors || []; }
}

let pendingToken = null;  // one prompt for every request that met a 401 at once

function askForToken(wasWrong) {
  if (pendingToken) return pendingToken;
  const dialog = document.getElementById('token-dialog');
  const input = document.getElementById('token-input');
  document.getElementById('token-reason').textContent = wasWrong
    ? 'The server refused that token. Enter the bearer token it was started with (--token); it is kept for this tab only.'
    : 'Enter the bearer token the server was started with (--token); it is kept for this tab only.';
  input.value = '';
  pendingToken = new Promise((resolve) => {
    const form = document.getElementById('token-form');
    const done = (event) => {
      event.preventDefault();
      if (!input.value) return;
      sessionStorage.setItem(TOKEN_KEY, input.value);
      form.removeEventListener('submit', done);
      dialog.close();
      pendingToken = null;
      resolve();
    };
    form.addEventListener('submit', done);
    // Escape would leave every request waiting: the dialog stays until a token is given.
    dialog.addEventListener('cancel', (event) => event.preventDefault());
    dialog.showModal();
    input.focus();
  });
  return pendingToken;
}

// GET (or POST with `body`, a string) `path`; answers the parsed JSON, or the text when
// `text` is set. Throws ApiError for an answer >= 400 other than 401, which asks for the
// token and tries again.
export async function api(path, { method = 'GET', body, accept = 'application/json', text = false, headers = {} } = {}) {
  for (;;) {
    const token = sessionStorage.getItem(TOKEN_KEY);
    const all = { Accept: accept, ...headers };
    if (token) all.Authorization = `Bearer ${token}`;
    if (body !== undefined) all['Content-Type'] = 'application/json';
    const response = await fetch(path, {
      method, headers: all, body: method === 'POST' ? (body ?? '') : undefined, cache: 'no-store',
    });
    if (response.status === 401) {
      sessionStorage.removeItem(TOKEN_KEY);
      await askForToken(Boolean(token));
      continue;
    }
    if (!response.ok) {
      let problem;
      try { problem = await response.json(); } catch { problem = { title: response.statusText }; }
      throw new ApiError(response.status, problem);
    }
    return text ? response.text() : response.json();
  }
}

// Every item of a paginated listing (`key` is its array: "jobs", "sweeps", ...).
export async function allPages(path, key, pageSize = 1000) {
  const items = [];
  let token = null;
  do {
    const sep = path.includes('?') ? '&' : '?';
    const page = await api(`${path}${sep}page_size=${pageSize}${token ? `&page_token=${encodeURIComponent(token)}` : ''}`);
    items.push(...page[key]);
    token = page.next_page_token;
  } while (token);
  return items;
}
