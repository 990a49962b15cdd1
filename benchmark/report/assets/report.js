/* uuvbench report pages: sortable, filterable tables and filterable plotly figures.
 * Inlined into every page by benchmark/report/htmlkit.py. Data: the JSON of <script type="application/json"
 * id="ub-data">: {tables: [...], figures: [...], filters: [...]} (see htmlkit.py for the shapes). */
(function () {
  "use strict";
  var DATA = JSON.parse(document.getElementById("ub-data").textContent);
  var SEL = {};  // filter key -> Set of selected values (absent key: no filter)

  function fmtNum(v, digits) {  // like Python's "%.{digits}g"
    if (v === null || v === undefined || (typeof v === "number" && isNaN(v))) return "\u2013";
    if (typeof v !== "number") return String(v);
    if (!isFinite(v)) return v > 0 ? "inf" : "-inf";
    if (v === 0) return "0";
    var e = Math.floor(Math.log10(Math.abs(v)));
    var s;
    if (e < -4 || e >= digits) {
      s = v.toExponential(digits - 1).replace(/\.?0+e/, "e").replace(/e([+-])(\d)$/, "e$10$2");
    } else {
      s = v.toFixed(Math.max(0, digits - 1 - e));
      if (s.indexOf(".") >= 0) s = s.replace(/0+$/, "").replace(/\.$/, "");
    }
    return s;
  }

  function esc(s) {
    return String(s).replace(/[&<>"']/g, function (c) {
      return {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;"}[c];
    });
  }

  function rowKeys(spec, row) {  // spec.filter: {filterKey: [field indices]} -> {filterKey: [values]}
    var out = {};
    if (!spec.filter) return out;
    for (var k in spec.filter) {
      out[k] = spec.filter[k].map(function (i) { return row[i]; }).filter(function (v) {
        return v !== null && v !== undefined;
      });
    }
    return out;
  }

  function rowVisible(keys) {  // keys: {filterKey: [values]}; every value of every filtered key selected
    for (var k in keys) {
      if (!SEL[k]) continue;
      var vals = keys[k];
      for (var i = 0; i < vals.length; i++) if (!SEL[k].has(String(vals[i]))) return false;
    }
    return true;
  }

  function cellHtml(col, v, row, t) {
    var text = col.type === "num" ? fmtNum(v, col.digits || 3) : (v === null || v === undefined ? "\u2013" : v);
    if (col.missing !== undefined && row[col.missing] > 0) text += " (" + row[col.missing] + ")";
    var link = col.link !== undefined ? row[col.link] : null;
    var cls = col.type === "num" ? "" : "s";
    if (col.classes && col.classes[String(v)]) cls += " " + col.classes[String(v)];
    if (col.cls !== undefined && row[col.cls]) cls += " " + row[col.cls];
    var inner = esc(text);
    if (link) inner = '<a href="' + esc(link) + '">' + inner + "</a>";
    else if (col.cmd !== undefined && row[col.cmd]) {
      inner = '<span title="no page in this report; make one with: ' + esc(DATA.show_prefix + row[col.cmd])
        + '">' + inner + "</span>";
    }
    return '<td class="' + cls + '">' + inner + "</td>";
  }

  function compare(a, b, type) {
    var na = a === null || a === undefined || (typeof a === "number" && isNaN(a));
    var nb = b === null || b === undefined || (typeof b === "number" && isNaN(b));
    if (na || nb) return na === nb ? 0 : (na ? 1 : -1);  // missing values last, both ways
    if (type === "num") return a - b;
    return String(a).localeCompare(String(b), undefined, {numeric: true});
  }

  function Table(spec) {
    this.spec = spec;
    this.el = document.getElementById(spec.id);
    this.order = spec.rows.map(function (_, i) { return i; });
    this.sortCol = null; this.sortDir = 1; this.page = 0;
    this.build();
  }
  Table.prototype.build = function () {
    var self = this, spec = this.spec;
    var head = spec.columns.map(function (c, j) {
      var unit = c.unit ? ' <span class="u">(' + esc(c.unit) + ")</span>" : "";
      return '<th data-col="' + j + '" class="' + (c.type === "num" ? "" : "s") + '" title="' + esc(c.doc || "")
        + '" aria-sort="none">' + esc(c.label) + unit + "</th>";
    }).join("");
    this.el.innerHTML = '<div class="ub-count"></div><div class="ub-wrap"><table class="ub-table" id="'
      + spec.id + '-table"><thead><tr>' + head + "</tr></thead><tbody></tbody></table></div>"
      + '<div class="ub-pager"></div>';
    this.el.querySelectorAll("th").forEach(function (th) {
      th.addEventListener("click", function () { self.sortBy(Number(th.getAttribute("data-col"))); });
    });
    this.render();
  };
  Table.prototype.sortBy = function (j) {
    var col = this.spec.columns[j], rows = this.spec.rows, key = col.sort !== undefined ? col.sort : col.key;
    this.sortDir = this.sortCol === j ? -this.sortDir : 1;
    this.sortCol = j;
    var dir = this.sortDir;
    var idx = this.spec.rows.map(function (_, i) { return i; });
    idx.sort(function (a, b) {  // stable: ties keep the table's own order
      var c = compare(rows[a][key], rows[b][key], col.type);
      var missing = rows[a][key] === null || rows[b][key] === null;
      return (missing ? c : dir * c) || a - b;
    });
    this.order = idx;
    this.page = 0;
    this.el.querySelectorAll("th").forEach(function (th) { th.setAttribute("aria-sort", "none"); });
    this.el.querySelector('th[data-col="' + j + '"]').setAttribute("aria-sort", dir > 0 ? "ascending" : "descending");
    this.render();
  };
  Table.prototype.render = function () {
    var spec = this.spec, self = this;
    var vis = this.order.filter(function (i) { return rowVisible(rowKeys(spec, spec.rows[i])); });
    var per = spec.page_size || 0, pages = per ? Math.max(1, Math.ceil(vis.length / per)) : 1;
    if (this.page >= pages) this.page = pages - 1;
    var shown = per ? vis.slice(this.page * per, (this.page + 1) * per) : vis;
    var html = shown.map(function (i) {
      var row = spec.rows[i];
      return '<tr data-row="' + i + '">' + spec.columns.map(function (c) {
        return cellHtml(c, row[c.key], row, spec);
      }).join("") + "</tr>";
    }).join("");
    this.el.querySelector("tbody").innerHTML = html;
    this.el.querySelector(".ub-count").textContent = vis.length + " of " + spec.rows.length + " rows shown"
      + (per && pages > 1 ? " (page " + (this.page + 1) + " of " + pages + ")" : "");
    var pager = this.el.querySelector(".ub-pager");
    pager.innerHTML = "";
    if (per && pages > 1) {
      [["\u00AB first", 0], ["\u2039 previous", this.page - 1], ["next \u203A", this.page + 1],
       ["last \u00BB", pages - 1]].forEach(function (b) {
        var btn = document.createElement("button");
        btn.textContent = b[0];
        btn.disabled = b[1] < 0 || b[1] >= pages || b[1] === self.page;
        btn.addEventListener("click", function () { self.page = b[1]; self.render(); });
        pager.appendChild(btn);
      });
    }
  };

  var TABLES = (DATA.tables || []).map(function (t) { return new Table(t); });

  // figures: a trace may carry "method_key" (hidden when that method is filtered out) and "key_fields":
  // {filterKey: index into each point's customdata}, or "keys": {filterKey: [value per point]}; filtered
  // copies go to Plotly.react, so the figures follow the filters like the tables.
  function filteredTrace(tr) {
    var out = {}, k;
    for (k in tr) if (k !== "keys" && k !== "method_key" && k !== "key_fields") out[k] = tr[k];
    if (tr.method_key && SEL.method && !SEL.method.has(tr.method_key)) { out.visible = false; return out; }
    if (!tr.keys && !tr.key_fields) return out;
    var n = Math.max(tr.x ? tr.x.length : 0, tr.y ? tr.y.length : 0), keep = [];
    for (var i = 0; i < n; i++) {
      var pk = {};
      if (tr.keys) for (k in tr.keys) pk[k] = [tr.keys[k][i]];
      if (tr.key_fields) for (k in tr.key_fields) pk[k] = [tr.customdata[i][tr.key_fields[k]]];
      if (rowVisible(pk)) keep.push(i);
    }
    ["x", "y", "customdata", "text", "error_y", "hovertext"].forEach(function (f) {
      if (Array.isArray(tr[f])) out[f] = keep.map(function (i) { return tr[f][i]; });
    });
    if (tr.error_y && Array.isArray(tr.error_y.array)) {
      out.error_y = Object.assign({}, tr.error_y, {
        array: keep.map(function (i) { return tr.error_y.array[i]; }),
        arrayminus: tr.error_y.arrayminus ? keep.map(function (i) { return tr.error_y.arrayminus[i]; }) : undefined
      });
    }
    return out;
  }

  function drawFigures(first) {
    if (typeof Plotly === "undefined") {
      document.querySelectorAll(".ub-fig").forEach(function (d) {
        d.textContent = "The interactive figure needs plotly.min.js beside this page (written by uuvbench report).";
      });
      return;
    }
    (DATA.figures || []).forEach(function (f) {
      var el = document.getElementById(f.id);
      if (!el) return;
      Plotly.react(el, f.data.map(filteredTrace), f.layout, {responsive: true, displaylogo: false});
      if (first) {
        el.on("plotly_click", function (ev) {
          var p = ev.points && ev.points[0], cd = p && p.customdata;
          if (!cd) return;
          var url = cd[0], cmd = cd[1] ? DATA.show_prefix + cd[1] : "";
          if (url) { window.location.href = url; return; }
          var msg = document.getElementById(f.id + "-msg");
          if (msg && cmd) { msg.style.display = "block"; msg.textContent = "No page for this scenario in the report; make one with: " + cmd; }
        });
      }
    });
  }

  function applyFilters() {
    document.querySelectorAll("#ub-filters fieldset").forEach(function (fs) {
      var key = fs.getAttribute("data-key"), s = new Set();
      fs.querySelectorAll("input[type=checkbox]").forEach(function (cb) { if (cb.checked) s.add(cb.value); });
      SEL[key] = s;
    });
    TABLES.forEach(function (t) { t.page = 0; t.render(); });
    drawFigures(false);
  }

  document.querySelectorAll("#ub-filters input[type=checkbox]").forEach(function (cb) {
    cb.addEventListener("change", applyFilters);
  });
  document.querySelectorAll("#ub-filters button[data-all]").forEach(function (b) {
    b.addEventListener("click", function () {
      var on = b.getAttribute("data-all") === "1";
      b.closest("fieldset").querySelectorAll("input[type=checkbox]").forEach(function (cb) { cb.checked = on; });
      applyFilters();
    });
  });
  drawFigures(true);
  window.UB = {tables: TABLES, applyFilters: applyFilters, fmtNum: fmtNum};
})();
