// A table of many rows: sortable by any column, filtered by text (and by status where
// there is one), a page of rows at a time, and navigable with the keyboard: Up/Down move
// between rows, PageUp/PageDown and Home/End between pages, Enter opens the row.
import { h } from './format.js';

export class DataTable {
  // columns: [{id, label, value(row) -> sortable value, render(row) -> Node|string,
  //            numeric}]; key(row) names a row; open(row) is called on Enter or a click.
  constructor({ caption, columns, key, open, pageSize = 100, statusFilter = false, initialSort = null }) {
    this.columns = columns;
    this.key = key;
    this.open = open;
    this.pageSize = pageSize;
    this.rows = [];
    this.view = [];
    this.page = 0;
    this.sort = initialSort;  // {id, descending}
    this.filterText = '';
    this.status = '';
    this.current = null;  // key of the row with the roving tabindex

    const id = `t${Math.random().toString(36).slice(2, 8)}`;
    this.filterInput = h('input', { type: 'search', id: `${id}-filter`, placeholder: 'text in any column', oninput: () => { this.filterText = this.filterInput.value.trim().toLowerCase(); this.page = 0; this.refresh(); } });
    const controls = [h('label', { for: `${id}-filter` }, 'Filter '), this.filterInput];
    if (statusFilter) {
      this.statusSelect = h('select', { id: `${id}-status`, onchange: () => { this.status = this.statusSelect.value; this.page = 0; this.refresh(); } },
        ['', 'queued', 'running', 'succeeded', 'failed', 'cancelled'].map((s) => h('option', { value: s }, s || 'any')));
      controls.push(' ', h('label', { for: `${id}-status` }, 'Status '), this.statusSelect);
    }
    this.info = h('span', { class: 'table-info', 'aria-live': 'polite' });
    this.prev = h('button', { type: 'button', onclick: () => this.goPage(this.page - 1) }, '← Previous');
    this.next = h('button', { type: 'button', onclick: () => this.goPage(this.page + 1) }, 'Next →');
    this.headRow = h('tr');
    this.body = h('tbody', { onkeydown: (e) => this.onKey(e), onclick: (e) => this.onClick(e) });
    this.table = h('table', { class: 'data' }, h('caption', {}, caption), h('thead', {}, this.headRow), this.body);
    this.element = h('div', { class: 'data-table' },
      h('div', { class: 'table-controls' }, ...controls, ' ', this.prev, ' ', this.next, ' ', this.info),
      h('div', { class: 'table-scroll' }, this.table));
    this.renderHead();
  }

  setRows(rows) {
    this.rows = rows;
    this.refresh();
  }

  renderHead() {
    this.headRow.replaceChildren(...this.columns.map((c) => {
      const sorted = this.sort && this.sort.id === c.id;
      const th = h('th', { scope: 'col', class: c.numeric ? 'num' : null, 'aria-sort': sorted ? (this.sort.descending ? 'descending' : 'ascending') : 'none' },
        h('button', { type: 'button', onclick: () => this.sortBy(c.id) }, c.label,
          h('span', { class: 'sort-mark', 'aria-hidden': 'true' }, sorted ? (this.sort.descending ? ' ▼' : ' ▲') : '')));
      return th;
    }));
  }

  sortBy(id) {
    this.sort = this.sort && this.sort.id === id ? { id, descending: !this.sort.descending } : { id, descending: false };
    this.renderHead();
    this.refresh();
  }

  // Applies filter and sort, and shows the current page.
  refresh() {
    let rows = this.rows;
    if (this.status) rows = rows.filter((r) => r.status === this.status);
    if (this.filterText) {
      rows = rows.filter((r) => this.columns.some((c) => String(c.value(r) ?? '').toLowerCase().includes(this.filterText)));
    }
    if (this.sort) {
      const column = this.columns.find((c) => c.id === this.sort.id);
      const sign = this.sort.descending ? -1 : 1;
      rows = rows.map((r, i) => [column.value(r), i, r]);
      rows.sort((a, b) => {
        const x = a[0], y = b[0];
        if (x === y) return a[1] - b[1];
        if (x === null || x === undefined || x === '') return 1;  // blanks last either way
        if (y === null || y === undefined || y === '') return -1;
        return (x < y ? -1 : 1) * sign;
      });
      rows = rows.map((e) => e[2]);
    }
    this.view = rows;
    const pages = Math.max(1, Math.ceil(rows.length / this.pageSize));
    this.page = Math.min(this.page, pages - 1);
    this.renderPage();
  }

  goPage(page, focusAt = null) {
    const pages = Math.max(1, Math.ceil(this.view.length / this.pageSize));
    if (page < 0 || page >= pages) return;
    this.page = page;
    if (focusAt !== null) {
      const start = page * this.pageSize;
      const row = this.view[Math.min(start + focusAt, this.view.length - 1)];
      this.current = row ? String(this.key(row)) : null;
    }
    this.renderPage(focusAt !== null);
  }

  renderPage(focus = false) {
    const hadFocus = focus || this.body.contains(document.activeElement);
    const start = this.page * this.pageSize;
    const rows = this.view.slice(start, start + this.pageSize);
    if (!rows.some((r) => String(this.key(r)) === this.current)) this.current = rows.length ? String(this.key(rows[0])) : null;
    const fragment = document.createDocumentFragment();
    for (const row of rows) {
      const key = String(this.key(row));
      fragment.append(h('tr', { tabindex: key === this.current ? '0' : '-1', 'data-key': String(key) },
        ...this.columns.map((c) => h('td', { class: c.numeric ? 'num' : null }, c.render ? c.render(row) : String(c.value(row) ?? '')))));
    }
    this.body.replaceChildren(fragment);
    const total = this.view.length;
    this.info.textContent = total === 0 ? 'no rows' : `rows ${start + 1}–${start + rows.length} of ${total}` + (total !== this.rows.length ? ` (of ${this.rows.length})` : '');
    this.prev.disabled = this.page === 0;
    this.next.disabled = start + this.pageSize >= total;
    if (hadFocus) this.focusCurrent();
  }

  focusCurrent() {
    const row = this.body.querySelector(`tr[data-key="${CSS.escape(String(this.current))}"]`);
    if (row) row.focus();
  }

  onKey(event) {
    const row = event.target.closest('tr');
    if (!row || event.target !== row) return;  // keys on a button inside a row are its own
    const rows = [...this.body.rows];
    const at = rows.indexOf(row);
    let to = null;
    switch (event.key) {
      case 'ArrowDown': to = at + 1; break;
      case 'ArrowUp': to = at - 1; break;
      case 'Home': if (event.ctrlKey) { this.goPage(0, 0); event.preventDefault(); return; } to = 0; break;
      case 'End': to = rows.length - 1; break;
      case 'PageDown': this.goPage(this.page + 1, 0); event.preventDefault(); return;
      case 'PageUp': this.goPage(this.page - 1, 0); event.preventDefault(); return;
      case 'Enter': if (this.open) this.open(this.view[this.page * this.pageSize + at]); event.preventDefault(); return;
      default: return;
    }
    event.preventDefault();
    if (to < 0 && this.page > 0) return this.goPage(this.page - 1, this.pageSize - 1);
    if (to >= rows.length) return this.goPage(this.page + 1, 0);
    if (to < 0) return;
    row.tabIndex = -1;
    rows[to].tabIndex = 0;
    this.current = rows[to].dataset.key;
    rows[to].focus();
  }

  onClick(event) {
    if (event.target.closest('a, button, input, select')) return;
    const row = event.target.closest('tr');
    if (!row) return;
    const rows = [...this.body.rows];
    for (const r of rows) r.tabIndex = -1;
    row.tabIndex = 0;
    this.current = row.dataset.key;
    if (this.open) this.open(this.view[this.page * this.pageSize + rows.indexOf(row)]);
  }
}
