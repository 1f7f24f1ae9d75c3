// Image viewer: reference vs a method with a wipe slider (or hover to swap), an exposure
// slider over the pre-rendered stops, wheel zoom. Plain JS, no dependencies.
(function () {
  "use strict";
  function el(tag, attrs, parent) {
    var e = document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) { e.setAttribute(k, attrs[k]); });
    if (parent) parent.appendChild(e);
    return e;
  }
  function setup(root) {
    var images = JSON.parse(root.getAttribute("data-images"));
    if (!images.length) return;
    var stops = Object.keys(images[0].stops).map(Number).sort(function (a, b) { return a - b; });
    var controls = el("div", { "class": "controls" }, root);
    var pick = el("select", { "class": "method" }, controls);
    images.forEach(function (im, i) { var o = el("option", { value: String(i) }, pick); o.textContent = im.label; });
    pick.value = String(Math.min(1, images.length - 1));
    var expLabel = el("label", {}, controls); expLabel.textContent = "exposure ";
    var exp = el("input", { type: "range", min: "0", max: String(stops.length - 1), step: "1",
                            value: String(stops.indexOf(0) >= 0 ? stops.indexOf(0) : 0), "class": "exposure" }, expLabel);
    // data-wipe names the two sides (default: the scene gallery's reference | method)
    var wipeLabel = el("label", {}, controls);
    wipeLabel.textContent = (root.getAttribute("data-wipe") || "reference | method") + " ";
    var wipe = el("input", { type: "range", min: "0", max: "100", value: "50", "class": "wipe" }, wipeLabel);
    var info = el("span", { "class": "info" }, controls);
    var frame = el("div", { "class": "frame" }, root);
    var base = el("img", { alt: images[0].label }, frame);
    var top = el("img", { alt: "method", "class": "top" }, frame);
    var zoom = 1, ox = 0, oy = 0, hover = false;
    function update() {
      var s = String(stops[Number(exp.value)]);
      base.src = images[0].stops[s];
      top.src = images[Number(pick.value)].stops[s];
      var w = hover ? 100 : Number(wipe.value);
      top.style.clipPath = "inset(0 0 0 " + w + "%)";
      var t = "translate(" + ox + "px," + oy + "px) scale(" + zoom + ")";
      base.style.transform = t; top.style.transform = t;
      top.style.width = base.clientWidth ? base.clientWidth + "px" : "100%";
      info.textContent = "left: " + images[0].label + ", right: " + images[Number(pick.value)].label + ", " +
        (stops[Number(exp.value)] >= 0 ? "+" : "") + stops[Number(exp.value)] + " stops, zoom " + zoom.toFixed(1) + "x";
    }
    frame.addEventListener("wheel", function (ev) {
      ev.preventDefault();
      var r = frame.getBoundingClientRect(), mx = ev.clientX - r.left, my = ev.clientY - r.top;
      var z = Math.min(16, Math.max(1, zoom * (ev.deltaY < 0 ? 1.25 : 0.8)));
      ox = mx - (mx - ox) * z / zoom; oy = my - (my - oy) * z / zoom; zoom = z;
      if (zoom === 1) { ox = 0; oy = 0; }
      update();
    }, { passive: false });
    frame.addEventListener("mouseenter", function (ev) { hover = ev.shiftKey; update(); });
    frame.addEventListener("mouseleave", function () { hover = false; update(); });
    [pick, exp, wipe].forEach(function (c) { c.addEventListener("input", update); });
    update();
  }
  var viewers = document.querySelectorAll(".viewer[data-images]");
  try {
    Array.prototype.forEach.call(viewers, setup);
  } catch (e) {
    window.__reportErrors.push(String(e));
  }
  // Marker for the headless-browser test: scripts ran, how many errors, how many viewers.
  function mark() {
    var status = document.getElementById("report-status");
    var broken = Array.prototype.filter.call(document.images, function (img) {
      return img.complete && img.naturalWidth === 0;
    }).length;
    var loaded = Array.prototype.filter.call(document.images, function (img) {
      return img.complete && img.naturalWidth > 0;
    }).length;
    status.setAttribute("data-status", window.__reportErrors.length ? "errors" : "ok");
    status.setAttribute("data-errors", String(window.__reportErrors.length));
    status.setAttribute("data-viewers", String(document.querySelectorAll(".viewer .frame").length));
    status.setAttribute("data-broken-images", String(broken));
    status.setAttribute("data-images", String(document.images.length));
    status.setAttribute("data-loaded-images", String(loaded));
    status.setAttribute("data-viewport-width", String(window.innerWidth));
    status.setAttribute("data-page-width", String(document.documentElement.scrollWidth));
    status.setAttribute("data-matrix-boxes", matrixBoxes());
    status.textContent = window.__reportErrors.length ? "script errors: " + window.__reportErrors.join("; ") : "ok";
  }
  // The matrices' scroll boxes, "right:visible width:content width:first column's offset" each
  // (comma-separated): the offset is measured scrolled to the far right, where a fixed first
  // column still sits at the box's left edge (0); only with ?layout in the URL (the browser test).
  function matrixBoxes() {
    if (!/[?&]layout\b/.test(window.location.search)) return "";
    return Array.prototype.map.call(document.querySelectorAll(".matrix-scroll"), function (box) {
      var rows = Array.prototype.filter.call(box.querySelectorAll("tbody tr"), function (tr) { return tr.cells.length > 1; });
      var r = box.getBoundingClientRect(), first = rows.length ? rows[0].cells[0] : null, offset = 0;
      if (first) {
        box.scrollLeft = box.scrollWidth;
        offset = first.getBoundingClientRect().left - box.getBoundingClientRect().left;
        box.scrollLeft = 0;
      }
      return [Math.round(r.right), box.clientWidth, box.scrollWidth, Math.round(offset)].join(":");
    }).join(",");
  }
  if (document.readyState === "complete") mark(); else window.addEventListener("load", mark);
})();
