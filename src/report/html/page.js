// rouleau report: filter and sort, nothing fetched. A filter can be given in
// the address: #doubtful, #flag=flat, #group=dextran%2010%20mg%2Fml, #q=text
// (joined by &). The body's data-shown-rows / data-shown-cards say what is shown.
(function () {
  "use strict";
  var $ = function (id) { return document.getElementById(id); };
  var rows = Array.prototype.slice.call(document.querySelectorAll("tr.itf"));
  var cards = Array.prototype.slice.call(document.querySelectorAll(".card"));
  function state() {
    return {
      doubtful: $("f-doubtful").checked,
      flag: $("f-flag").value,
      group: $("f-group").value,
      q: $("f-q").value.toLowerCase()
    };
  }
  function matches(el, s) {
    var flags = (el.getAttribute("data-doubt") || "").split(" ").filter(Boolean);
    if (s.doubtful && flags.length === 0) return false;
    if (s.flag && flags.indexOf(s.flag) < 0) return false;
    if (s.group && el.getAttribute("data-group") !== s.group) return false;
    if (s.q && (el.getAttribute("data-file") || "").toLowerCase().indexOf(s.q) < 0) return false;
    return true;
  }
  function apply() {
    var s = state(), shownRows = 0, shownCards = 0;
    rows.forEach(function (r) {
      var on = matches(r, s);
      r.hidden = !on;
      if (on && r.closest("#interfaces")) shownRows++;
    });
    cards.forEach(function (c) {
      var on = matches(c, s);
      c.hidden = !on;
      if (on) shownCards++;
    });
    document.body.setAttribute("data-shown-rows", shownRows);
    document.body.setAttribute("data-shown-cards", shownCards);
    $("f-count").textContent = shownRows + " interfaces, " + shownCards + " pages shown";
  }
  function fromHash() {
    var h = decodeURIComponent(location.hash.replace(/^#/, ""));
    h.split("&").forEach(function (kv) {
      var i = kv.indexOf("="), k = i < 0 ? kv : kv.slice(0, i), v = i < 0 ? "" : kv.slice(i + 1);
      if (k === "doubtful") $("f-doubtful").checked = true;
      if (k === "flag") $("f-flag").value = v;
      if (k === "group") $("f-group").value = v;
      if (k === "q") $("f-q").value = v;
    });
  }
  function sortBy(table, col, type) {
    var body = table.tBodies[0], th = table.tHead.rows[0].cells[col];
    var dir = th.getAttribute("data-dir") === "asc" ? -1 : 1;
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (c) { c.removeAttribute("data-dir"); });
    th.setAttribute("data-dir", dir === 1 ? "asc" : "desc");
    var key = function (tr) {
      var td = tr.cells[col];
      if (!td) return "";
      var v = td.getAttribute("data-v");
      if (type === "n") return v === null || v === "" ? Infinity : parseFloat(v);
      return (v !== null ? v : td.textContent).toLowerCase();
    };
    Array.prototype.slice.call(body.rows)
      .sort(function (a, b) { var x = key(a), y = key(b); return x < y ? -dir : x > y ? dir : 0; })
      .forEach(function (tr) { body.appendChild(tr); });
  }
  Array.prototype.forEach.call(document.querySelectorAll("table.sortable"), function (t) {
    Array.prototype.forEach.call(t.tHead.rows[0].cells, function (th, i) {
      th.addEventListener("click", function () { sortBy(t, i, th.getAttribute("data-type")); });
    });
  });
  ["f-doubtful", "f-flag", "f-group", "f-q"].forEach(function (id) {
    $(id).addEventListener("input", apply);
    $(id).addEventListener("change", apply);
  });
  window.addEventListener("hashchange", function () { fromHash(); apply(); });
  fromHash();
  apply();
  document.body.setAttribute("data-js", "ready");
})();
