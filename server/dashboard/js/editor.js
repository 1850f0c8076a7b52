// A JSON editor: a text area with line numbers, where each error the server gives (with
// its JSON pointer) is marked on the line of the field it names and listed below with
// that line; choosing an error in the list selects the field.
import { h } from './format.js';

// Where each value of the JSON text starts: pointer -> offset of its key (for a member)
// or of the value (for an array item or the root). Answers null for text that does not
// parse, with the offset where it stopped.
export function locate(text) {
  const where = new Map();
  let i = 0;
  const fail = () => { throw Object.assign(new Error('bad JSON'), { at: i }); };
  const space = () => { while (i < text.length && ' \t\r\n'.includes(text[i])) i++; };
  const string = () => {
    if (text[i] !== '"') fail();
    let out = '';
    for (i++; i < text.length && text[i] !== '"'; i++) {
      if (text[i] === '\\') { out += text.slice(i, i + 2); i++; } else out += text[i];
    }
    if (text[i] !== '"') fail();
    i++;
    return JSON.parse(`"${out}"`);
  };
  const escape = (key) => key.replace(/~/g, '~0').replace(/\//g, '~1');
  const value = (pointer, start) => {
    space();
    if (!where.has(pointer)) where.set(pointer, start ?? i);
    if (text[i] === '{') {
      i++; space();
      if (text[i] === '}') { i++; return; }
      for (;;) {
        space();
        const keyAt = i;
        const key = string();
        space(); if (text[i] !== ':') fail(); i++;
        value(`${pointer}/${escape(key)}`, keyAt);
        space();
        if (text[i] === ',') { i++; continue; }
        if (text[i] === '}') { i++; return; }
        fail();
      }
    } else if (text[i] === '[') {
      i++; space();
      if (text[i] === ']') { i++; return; }
      for (let n = 0; ; n++) {
        value(`${pointer}/${n}`);
        space();
        if (text[i] === ',') { i++; continue; }
        if (text[i] === ']') { i++; return; }
        fail();
      }
    } else if (text[i] === '"') {
      string();
    } else {
      const m = /^(-?\d+(\.\d+)?([eE][+-]?\d+)?|true|false|null)/.exec(text.slice(i, i + 64));
      if (!m) fail();
      i += m[0].length;
    }
  };
  try {
    value('');
    space();
    if (i < text.length) fail();
    return { where };
  } catch (e) {
    return { where: null, at: e.at ?? i };
  }
}

function lineOf(text, offset) {
  let line = 1;
  for (let k = 0; k < offset && k < text.length; k++) if (text[k] === '\n') line++;
  return line;
}

export class JsonEditor {
  constructor({ id, label, value = '', rows = 22 }) {
    this.gutter = h('div', { class: 'gutter', 'aria-hidden': 'true' });
    this.errorsList = h('ul', { class: 'field-errors', id: `${id}-errors` });
    this.area = h('textarea', {
      id, rows: String(rows), spellcheck: 'false', autocomplete: 'off', 'aria-describedby': `${id}-errors`,
      oninput: () => this.renderGutter(), onscroll: () => { this.gutter.scrollTop = this.area.scrollTop; },
    });
    this.area.value = value;
    this.marks = new Map();  // line -> messages
    this.element = h('div', { class: 'json-editor' },
      h('label', { for: id }, label),
      h('div', { class: 'editor-box' }, this.gutter, this.area),
      this.errorsList);
    this.renderGutter();
  }

  get text() { return this.area.value; }

  renderGutter() {
    const lines = this.area.value.split('\n').length;
    const fragment = document.createDocumentFragment();
    for (let n = 1; n <= lines; n++) {
      const marked = this.marks.has(n);
      fragment.append(h('div', { class: marked ? 'line error' : 'line', 'data-line': String(n), title: marked ? this.marks.get(n).join('\n') : null }, marked ? `✖ ${n}` : String(n)));
    }
    this.gutter.replaceChildren(fragment);
    this.gutter.scrollTop = this.area.scrollTop;
  }

  clearErrors() {
    this.marks.clear();
    this.errorsList.replaceChildren();
    this.area.removeAttribute('aria-invalid');
    this.renderGutter();
  }

  // errors: [{pointer, detail}] from a problem answer. Each is put on the line of the
  // field it names (or of its nearest enclosing field that the text has).
  showErrors(errors) {
    this.clearErrors();
    const text = this.area.value;
    const { where, at } = locate(text);
    const items = [];
    for (const e of errors) {
      let offset = 0;
      if (!where) offset = at;
      else {
        let pointer = e.pointer || '';
        while (!where.has(pointer) && pointer) pointer = pointer.slice(0, pointer.lastIndexOf('/'));
        offset = where.get(pointer) ?? 0;
      }
      const line = lineOf(text, offset);
      if (!this.marks.has(line)) this.marks.set(line, []);
      this.marks.get(line).push(e.detail);
      const select = () => {
        this.area.focus();
        const end = text.indexOf('\n', offset);
        this.area.setSelectionRange(offset, end < 0 ? text.length : end);
      };
      items.push(h('li', { 'data-pointer': e.pointer || '', 'data-line': String(line) },
        h('button', { type: 'button', class: 'link', onclick: select }, `line ${line}`), ' ',
        h('code', {}, e.pointer || '(whole document)'), ': ', e.detail));
    }
    this.errorsList.replaceChildren(...items);
    this.area.setAttribute('aria-invalid', 'true');
    this.renderGutter();
  }
}
