// calica report.html: draws every plot placeholder (div.plot) with uPlot from
// the plot data embedded by validation/report_html.cc, then marks the page
// ready (see report_html.h for the DOM contract the tests rely on).
(function () {
  'use strict';
  var status = document.getElementById('report-status');
  var errors = document.getElementById('report-errors');

  function fail(message) {
    errors.hidden = false;
    errors.textContent += message + '\n';
    status.dataset.state = 'error';
  }

  function parseEmbedded(id) {
    try {
      return JSON.parse(document.getElementById(id).textContent);
    } catch (e) {
      fail(id + ': ' + e);
      return null;
    }
  }

  // uPlot options of one series spec {label, style, color, values}.
  function seriesOptions(s) {
    var o = { label: s.label, stroke: s.color, width: 1.5, spanGaps: false, points: { show: false } };
    if (s.style === 'points') {
      o.paths = function () { return null; };
      o.points = { show: true, size: 4, stroke: s.color, fill: s.color };
    } else if (s.style === 'step') {
      o.paths = uPlot.paths.stepped({ align: 1 });
    } else if (s.style === 'bars') {
      o.paths = uPlot.paths.bars({ size: [0.9, 100] });
      o.fill = s.color + '99';
    }
    return o;
  }

  function build(el, spec) {
    var bars = spec.series.some(function (s) { return s.style === 'bars'; });
    var y = {};
    if (spec.y_range) y.range = function () { return spec.y_range; };
    else if (bars) y.range = function (u, min, max) { return [0, Math.max(1, max * 1.1)]; };
    var opts = {
      title: spec.title,
      width: Math.max(300, el.clientWidth || 400),
      height: 220,
      scales: { x: { time: false }, y: y },
      axes: [{ label: spec.x_label }, { label: spec.y_label }],
      series: [{ label: spec.x_label }].concat(spec.series.map(seriesOptions)),
      legend: { live: false },  // labels only: dozens of plots, no hover tables
    };
    var data = [spec.x].concat(spec.series.map(function (s) { return s.values; }));
    return new uPlot(opts, data, el);
  }

  parseEmbedded('report-data');  // not drawn from, but a broken embedding must show
  var plots = parseEmbedded('plot-data');
  var built = 0;
  if (plots) {
    var placeholders = document.querySelectorAll('div.plot');
    for (var i = 0; i < placeholders.length; ++i) {
      var el = placeholders[i];
      try {
        var spec = plots.scenarios[Number(el.dataset.scenario)].plots[Number(el.dataset.plot)];
        build(el, spec);
        ++built;
      } catch (e) {
        fail('plot ' + el.dataset.scenario + '/' + el.dataset.plot + ': ' + e);
      }
    }
  }
  status.dataset.plots = String(built);
  if (status.dataset.state !== 'error') status.dataset.state = 'ready';
  document.title += ' [' + status.dataset.state + ']';
})();
