// The overview's full table: click a header to sort (again: reverse), type to filter rows.
// Offline, no library. The URL can preset both (?sort=COLUMN&dir=desc&filter=TEXT), which is
// also how the browser test checks them; the table says its state in data-sorted / data-shown.
(function () {
  function key(cell) {
    var v = cell.getAttribute("data-value");
    if (v !== null && v !== "") return parseFloat(v);
    return cell.textContent.trim().toLowerCase();
  }
  function compare(a, b) {
    var an = typeof a === "number" && !isNaN(a), bn = typeof b === "number" && !isNaN(b);
    if (an && bn) return a - b;
    if (an !== bn) return an ? -1 : 1;          // numbers before missing values
    return String(a) < String(b) ? -1 : String(a) > String(b) ? 1 : 0;
  }
  function sortBy(table, col, dir) {
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (r, s) { return dir * compare(key(r.cells[col]), key(s.cells[col])); });
    rows.forEach(function (r) { body.appendChild(r); });
    var name = table.tHead.rows[0].cells[col].textContent.trim();
    table.setAttribute("data-sorted", name + (dir > 0 ? " asc" : " desc"));
  }
  function filter(table, text) {
    var shown = 0, needle = text.trim().toLowerCase();
    Array.prototype.forEach.call(table.tBodies[0].rows, function (r) {
      var hit = !needle || r.textContent.toLowerCase().indexOf(needle) >= 0;
      r.style.display = hit ? "" : "none";
      shown += hit ? 1 : 0;
    });
    table.setAttribute("data-shown", String(shown));
  }
  function setup(table) {
    var heads = table.tHead.rows[0].cells, state = { col: -1, dir: 1 };
    Array.prototype.forEach.call(heads, function (th, i) {
      th.style.cursor = "pointer";
      th.title = "sort";
      th.addEventListener("click", function () {
        state.dir = state.col === i ? -state.dir : 1;
        state.col = i;
        sortBy(table, i, state.dir);
      });
    });
    var box = document.querySelector('input.table-filter[data-for="' + table.id + '"]');
    if (box) box.addEventListener("input", function () { filter(table, box.value); });
    var q = new URLSearchParams(window.location.search);
    if (q.get("filter") !== null) { if (box) box.value = q.get("filter"); filter(table, q.get("filter")); }
    else filter(table, "");
    if (q.get("sort") !== null) {
      var col = Array.prototype.findIndex.call(heads, function (th) { return th.textContent.trim() === q.get("sort"); });
      if (col >= 0) { state.col = col; state.dir = q.get("dir") === "desc" ? -1 : 1; sortBy(table, col, state.dir); }
    }
  }
  try {
    Array.prototype.forEach.call(document.querySelectorAll("table.sortable"), setup);
  } catch (e) {
    window.__reportErrors.push(String(e));
  }
})();
