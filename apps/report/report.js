// The views of `lostplot report`, drawn with Apache ECharts from the JSON
// that the executable embeds in #lostplot-data (built by apps/report_data.cc;
// its fields are described there). Every chart is an ECharts option; this
// file only arranges the data, it draws nothing itself.
//
// When all views are drawn, #lostplot-status gets data-state="ok" (or
// "error"), the list of chart ids, the render time and, per chart, the
// fraction of its canvas that is not background ("ink"), so that a test
// reading the DOM can tell that every view rendered.
(function () {
  'use strict';
  var t0 = performance.now();
  var data = JSON.parse(document.getElementById('lostplot-data').textContent);
  var charts = [];

  // Colours: healthy blue, faulty orange, flagged red, threshold dark grey.
  var C = {
    healthy: '#2f6db5', faulty: '#e07b00', flagged: '#c8102e', threshold: '#333333',
    speed: '#4a7f3a', cutoff: '#2f6db5', extrapolated: '#9aa5b1', fault: '#7b3fa0',
    label: 'rgba(224, 123, 0, 0.18)', flagArea: 'rgba(200, 16, 46, 0.20)',
    faultArea: 'rgba(123, 63, 160, 0.10)', dropArea: 'rgba(120, 120, 120, 0.25)',
    curves: ['#2f6db5', '#e07b00', '#2a9d8f', '#c8102e', '#7b3fa0', '#8c564b', '#d4a017', '#17becf', '#555555']
  };
  // ECharts has no hexagon symbol; this path is one (the paper's marker for
  // the 1.5 % false-positive operating point).
  var HEXAGON = 'path://M50 0 L93.3 25 L93.3 75 L50 100 L6.7 75 L6.7 25 Z';
  var STAR = 'path://M50 0 L61 35 L98 35 L68 57 L79 91 L50 70 L21 91 L32 57 L2 35 L39 35 Z';
  var FONT = { fontFamily: '"DejaVu Sans", "Liberation Sans", Arial, sans-serif' };
  var SPECTRAL = ['#0d0887', '#5302a3', '#8b0aa5', '#b83289', '#db5c68', '#f48849', '#febd2a', '#f0f921'];

  function el(tag, attrs, text) {
    var e = document.createElement(tag);
    for (var k in attrs || {}) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    return e;
  }
  function fmt(x, digits) {
    if (x === null || x === undefined || (typeof x === 'number' && !isFinite(x))) return '–';
    if (typeof x !== 'number') return String(x);
    if (x === 0) return '0';
    var a = Math.abs(x);
    if (a >= 1e-3 && a < 1e5) return String(Number(x.toPrecision(digits || 4)));
    return x.toExponential((digits || 4) - 1);
  }
  function fmtSci(x) { return (x === null || x === undefined || !isFinite(x)) ? '–' : Number(x).toExponential(2); }
  function pct(x) { return (x === null || x === undefined || !isFinite(x)) ? '–' : (100 * x).toFixed(1) + ' %'; }
  function section(id, title, note) {
    var s = el('section', { id: id });
    s.appendChild(el('h2', {}, title));
    if (note) s.appendChild(el('p', { 'class': 'note' }, note));
    document.getElementById('views').appendChild(s);
    return s;
  }
  function chartDiv(parent, id, cls) {
    var d = el('div', { id: id, 'class': 'chart' + (cls ? ' ' + cls : '') });
    parent.appendChild(d);
    return d;
  }
  function emptyNote(parent, id, text) {
    var d = el('div', { id: id, 'class': 'empty' }, text);
    parent.appendChild(d);
  }
  function draw(div, option) {
    var chart = echarts.init(div, null, { renderer: 'canvas' });
    option.animation = false;
    option.textStyle = FONT;
    chart.setOption(option);
    charts.push({ id: div.id, chart: chart });
    return chart;
  }
  // Per-input charts of reports with many inputs are drawn when they come
  // near the viewport, so that the page opens fast; '#all' in the URL (or at
  // most kEagerInputs inputs) draws everything at once.
  var kEagerInputs = 4;
  var eager = data.inputs.length <= kEagerInputs || /(^|[#&])all\b/.test(location.hash.slice(1));
  var pending = [];
  var observer = null;
  function drawLazy(div, option) {
    if (eager || typeof IntersectionObserver === 'undefined') { draw(div, option); return; }
    if (!observer) {
      observer = new IntersectionObserver(function (entries) {
        entries.forEach(function (entry) {
          if (!entry.isIntersecting) return;
          observer.unobserve(entry.target);
          var k = pending.indexOf(entry.target);
          if (k < 0) return;
          pending.splice(k, 1);
          try { draw(entry.target, entry.target.lostplotOption); } catch (e) { window.lostplotStatus.errors.push('lazy ' + entry.target.id + ': ' + e); }
          entry.target.lostplotOption = null;
          if (window.lostplotUpdateStatus) window.lostplotUpdateStatus();
        });
      }, { rootMargin: '400px 0px' });
    }
    div.lostplotOption = option;
    pending.push(div);
    observer.observe(div);
  }
  function table(parent, header, rows, rowClass) {
    var t = el('table');
    var tr = el('tr');
    header.forEach(function (h) { tr.appendChild(el('th', { 'class': h.num ? 'num' : '' }, h.name)); });
    t.appendChild(tr);
    rows.forEach(function (r, i) {
      var row = el('tr', { 'class': rowClass ? rowClass(i) : '' });
      r.forEach(function (c, j) { row.appendChild(el('td', { 'class': header[j].num ? 'num' : '' }, c)); });
      t.appendChild(row);
    });
    parent.appendChild(t);
    return t;
  }
  function kv(parent, pairs) {
    var d = el('div', { 'class': 'kv' });
    pairs.forEach(function (p) { d.appendChild(el('div', {}, p[0])); d.appendChild(el('div', {}, p[1])); });
    parent.appendChild(d);
  }
  function axisName(name) { return { name: name, nameLocation: 'middle', nameTextStyle: { color: '#333', fontSize: 13 } }; }
  function merge(a, b) { for (var k in b) a[k] = b[k]; return a; }
  // Axis times: whole seconds from 100 s on, else three significant digits.
  function timeLabel(v) { return Math.abs(v) >= 100 ? String(Math.round(v)) : String(Number(v.toPrecision(3))); }
  // The ends of a log10 PSD colour bar, with its unit on top.
  function colourBarText(lo, hi) {
    return ['log10 PSD\n((m/s)²/Hz)\n\n' + Number(hi).toFixed(1), Number(lo).toFixed(1)];
  }

  // ---------------------------------------------------------------- header
  function header() {
    var h = document.getElementById('header');
    var cfg = data.config;
    h.appendChild(el('h1', {}, data.title || 'lostplot report'));
    h.appendChild(el('div', { 'class': 'sub' },
      'lostplot ' + data.tool_version + ' · report written ' + data.created_utc +
      ' · ' + data.inputs.length + ' input' + (data.inputs.length === 1 ? '' : 's') +
      ' · config ' + cfg.path + (data.library_version ? ' · charts by Apache ECharts ' + data.library_version : '')));
    var prov = cfg.provenance;
    kv(h, [
      ['estimator', cfg.estimator || '(unnamed)'],
      ['signal', fmt(cfg.sample_rate_hz) + ' Hz, window ' + fmt(cfg.window_s) + ' s, hop ' + fmt(cfg.hop_s) +
        ' s, Welch segment ' + cfg.segment_length + ' samples (bin width ' + fmt(cfg.psd_bin_width_hz) + ' Hz)'],
      ['cut-off rule', cfg.cutoff_rule_text + '; speed bins of ' + fmt(cfg.bin_width_mps) + ' m/s'],
      ['threshold', fmtSci(cfg.threshold_m2_s2) + ' (m/s)² (' + cfg.threshold_rule + ', ' +
        pct(cfg.fp_rate) + ' of healthy windows above it)' + (cfg.debounce ? '; debounce ' + cfg.debounce : '')],
      ['calibrated', (prov.created_utc || '?') + ' by lostplot ' + (prov.tool_version || '?') + ' from ' +
        prov.inputs.length + ' file' + (prov.inputs.length === 1 ? '' : 's') + ', ' + prov.healthy_windows +
        ' healthy windows (' + prov.excluded_faulty_windows + ' faulty left out); flags ' +
        pct(prov.calibration_flagged_fraction) + ' of them']
    ]);
    var det = el('details');
    det.appendChild(el('summary', {}, 'Provenance: calibration inputs and report inputs'));
    table(det, [{ name: 'calibration input' }, { name: 'SHA-256' }, { name: 'samples', num: 1 },
      { name: 'windows', num: 1 }, { name: 'healthy', num: 1 }],
      prov.inputs.map(function (p) { return [p.path, p.sha256 || '–', String(p.samples), String(p.windows), String(p.healthy_windows)]; }));
    table(det, [{ name: 'report input' }, { name: 'samples', num: 1 }, { name: 'duration (s)', num: 1 },
      { name: 'rate (Hz)', num: 1 }, { name: 'windows', num: 1 }, { name: 'flagged', num: 1 }, { name: 'labels' }],
      data.inputs.map(function (p) {
        return [p.path, String(p.samples), fmt(p.duration_s), fmt(p.rate_hz), String(p.windows),
          pct(p.windows ? p.flagged_windows / p.windows : NaN), p.label_source];
      }));
    det.appendChild(el('div', { 'class': 'mono' }, data.command || ''));
    h.appendChild(det);
  }

  // ------------------------------------------------------- PSD heat maps
  function psdMaps() {
    var m = data.psd_map;
    var s = section('view-psd', 'Velocity PSD by speed bin, healthy vs faulty windows',
      'Mean Welch PSD of the velocity (sum of the three axes) over the windows of each ' + fmt(m.bin_width_mps) +
      ' m/s speed bin, log10 of (m/s)²/Hz; grey rows: no window of that class in the bin. ' +
      'Windows are classed by their labels' + (m.has_labels ? '' : ' (these inputs have none, so all count as healthy)') + '.');
    var row = el('div', { 'class': 'row' });
    s.appendChild(row);
    var freq = m.freq_hz.map(function (f) { return fmt(f, 3); });
    var speeds = m.speed_min_mps.map(function (v) { return fmt(v, 3); });
    var lo = m.log10_min, hi = m.log10_max;
    ['healthy', 'faulty'].forEach(function (cls) {
      var part = m[cls];
      var cells = [], empty = [];
      for (var b = 0; b < speeds.length; ++b) {
        var row_ = part.log10_psd[b];
        for (var f = 0; f < freq.length; ++f) {
          if (row_ === null) empty.push([f, b, 0]);
          else cells.push([f, b, row_[f]]);
        }
      }
      var div = chartDiv(row, 'chart-psd-' + cls, 'tall');
      draw(div, {
        title: { text: (cls === 'healthy' ? 'Healthy' : 'Faulty') + ' windows (' + part.windows + ')', left: 'center', top: 4, textStyle: { fontSize: 14 } },
        tooltip: {
          formatter: function (p) {
            if (p.seriesIndex === 1) return 'speed ' + speeds[p.value[1]] + ' m/s: no ' + cls + ' window';
            return 'speed ' + speeds[p.value[1]] + ' m/s, ' + freq[p.value[0]] + ' Hz<br>log10 PSD ' + fmt(p.value[2], 3) +
              '<br>' + part.counts[p.value[1]] + ' windows';
          }
        },
        grid: { left: 70, right: 90, top: 40, bottom: 58 },
        xAxis: merge({ type: 'category', data: freq, nameGap: 30, splitArea: { show: false } }, axisName('frequency (Hz)')),
        yAxis: merge({ type: 'category', data: speeds, nameGap: 48, axisLabel: { interval: Math.max(0, Math.ceil(speeds.length / 20) - 1) } },
          axisName('window speed (m/s), bin start')),
        visualMap: [{
          type: 'continuous', seriesIndex: 0, min: lo, max: hi, calculable: false, orient: 'vertical',
          right: 8, top: 'middle', itemHeight: 300, precision: 1, text: colourBarText(lo, hi), textStyle: { lineHeight: 15, fontSize: 11 },
          inRange: { color: SPECTRAL }
        }],
        legend: { data: [{ name: 'no data', icon: 'rect' }], bottom: 0, right: 10, itemStyle: { color: '#d0d4da' } },
        series: [
          { name: cls, type: 'heatmap', data: cells, progressive: 0 },
          { name: 'no data', type: 'heatmap', data: empty, itemStyle: { color: '#d0d4da' }, progressive: 0 }
        ]
      });
    });
  }

  // ----------------------------------------------------------- calibration
  function calibration() {
    var c = data.calibration;
    var s = section('view-calibration', 'Calibration: cut-off frequency and threshold against speed',
      'Per speed bin of the config: the cut-off f_co (Hz, left) and the threshold on the high-frequency power ((m/s)², log, right); ' +
      'below, the healthy calibration windows per bin. Shaded bins were extrapolated (too few healthy windows: ' +
      'nearest populated bin below, or the fitted speed model).');
    var div = chartDiv(s, 'chart-calibration', 'tall');
    var labels = c.speed_min_mps.map(function (v) { return fmt(v, 3); });
    var areas = [];
    for (var b = 0; b < labels.length; ++b) {
      if (!c.extrapolated[b]) continue;
      var e = b;
      while (e + 1 < labels.length && c.extrapolated[e + 1]) ++e;
      areas.push([{ xAxis: labels[b] }, { xAxis: labels[e] }]);
      b = e;
    }
    var measuredBar = c.healthy_windows.map(function (n, b) {
      return { value: n, itemStyle: { color: c.extrapolated[b] ? C.extrapolated : C.healthy } };
    });
    draw(div, {
      tooltip: {
        trigger: 'axis', axisPointer: { type: 'line' },
        formatter: function (ps) {
          var b = ps[0].dataIndex;
          return 'speed ' + fmt(c.speed_min_mps[b], 3) + '–' + fmt(c.speed_max_mps[b], 3) + ' m/s' +
            '<br>cut-off ' + fmt(c.cutoff_hz[b]) + ' Hz<br>threshold ' + fmtSci(c.threshold_m2_s2[b]) + ' (m/s)²' +
            '<br>' + c.healthy_windows[b] + ' healthy windows<br>' + (c.extrapolated[b] ? 'extrapolated (' + c.source[b] + ')' : 'measured');
        }
      },
      axisPointer: { link: [{ xAxisIndex: 'all' }] },
      legend: { top: 4, data: ['cut-off f_co', 'threshold', 'extrapolated bins', 'healthy windows'] },
      grid: [{ left: 80, right: 100, top: 40, height: '52%' }, { left: 80, right: 100, top: '72%', bottom: 50 }],
      xAxis: [
        { type: 'category', data: labels, gridIndex: 0, axisLabel: { show: false }, boundaryGap: true },
        merge({ type: 'category', data: labels, gridIndex: 1, nameGap: 28, boundaryGap: true,
          axisLabel: { interval: Math.max(0, Math.ceil(labels.length / 25) - 1) } }, axisName('window speed (m/s), bin start'))
      ],
      yAxis: [
        merge({ type: 'value', gridIndex: 0, min: 0, nameGap: 45 }, axisName('cut-off f_co (Hz)')),
        merge({ type: 'log', gridIndex: 0, nameGap: 70, axisLabel: { formatter: fmtSci }, splitLine: { show: false } }, axisName('threshold ((m/s)²)')),
        merge({ type: 'value', gridIndex: 1, nameGap: 55, minInterval: 1 }, axisName('healthy windows'))
      ],
      series: [
        {
          name: 'cut-off f_co', type: 'line', step: 'middle', xAxisIndex: 0, yAxisIndex: 0, data: c.cutoff_hz,
          color: C.cutoff, lineStyle: { width: 2.5 }, symbolSize: 6,
          markArea: { silent: true, itemStyle: { color: 'rgba(154, 165, 177, 0.28)' }, data: areas }
        },
        {
          name: 'threshold', type: 'line', step: 'middle', xAxisIndex: 0, yAxisIndex: 1, data: c.threshold_m2_s2,
          color: C.threshold, lineStyle: { width: 2, type: 'dashed' }, symbol: 'diamond', symbolSize: 6
        },
        { name: 'extrapolated bins', type: 'bar', xAxisIndex: 0, yAxisIndex: 0, data: [], color: 'rgba(154, 165, 177, 0.5)' },
        { name: 'healthy windows', type: 'bar', xAxisIndex: 1, yAxisIndex: 2, data: measuredBar, color: C.healthy, barCategoryGap: '15%' }
      ]
    });
  }

  // ------------------------------------------------------------- timeline
  function intervalsToAreas(list, name) {
    return list.map(function (iv, k) {
      var a = { xAxis: iv[0] };
      if (name) {
        // Neighbouring fault names alternate between the top and the bottom.
        a.name = iv[2];
        a.label = { position: k % 2 ? 'insideBottomLeft' : 'insideTopLeft' };
      }
      return [a, { xAxis: iv[1] }];
    });
  }
  function timeline(input, i, parent) {
    var div = chartDiv(parent, 'chart-timeline-' + i, 'tall');
    var w = input.windows_series, th = input.threshold;
    var speed = [], score = [], thr = [];
    for (var k = 0; k < input.speed.t.length; ++k) speed.push([input.speed.t[k], input.speed.v[k]]);
    for (k = 0; k < w.t.length; ++k) score.push([w.t[k], w.score[k]]);
    for (k = 0; k < th.t.length; ++k) thr.push([th.t[k], th.v[k]]);
    var faultAreas = intervalsToAreas(input.faults, true);
    var labelAreas = intervalsToAreas(input.faulty_labels, false);
    var flagAreas = intervalsToAreas(input.flagged, false);
    var dropAreas = intervalsToAreas(input.dropouts, false);
    function area(name, color) { return { name: name, icon: 'rect', itemStyle: { color: color } }; }
    var legend = ['speed |v|', 'score', 'threshold', area('flagged', 'rgba(200, 16, 46, 0.45)')];
    if (labelAreas.length) legend.push(area('labelled faulty', 'rgba(224, 123, 0, 0.45)'));
    if (faultAreas.length) legend.push(area('injected fault', 'rgba(123, 63, 160, 0.35)'));
    if (dropAreas.length) legend.push(area('dropout', 'rgba(120, 120, 120, 0.5)'));
    var series = [
      { name: 'speed |v|', type: 'line', xAxisIndex: 0, yAxisIndex: 0, data: speed, showSymbol: false, color: C.speed, lineStyle: { width: 1 } },
      { name: 'score', type: 'line', xAxisIndex: 1, yAxisIndex: 1, data: score, showSymbol: false, color: C.healthy, lineStyle: { width: 1 } },
      { name: 'threshold', type: 'line', xAxisIndex: 1, yAxisIndex: 1, data: thr, showSymbol: false, color: C.threshold, lineStyle: { width: 1.5, type: 'dashed' } },
      {
        name: 'flagged', type: 'line', xAxisIndex: 1, yAxisIndex: 1, data: [], color: C.flagged,
        markArea: { silent: true, itemStyle: { color: C.flagArea }, data: flagAreas }
      }
    ];
    if (labelAreas.length) {
      series.push({ name: 'labelled faulty', type: 'line', xAxisIndex: 0, yAxisIndex: 0, data: [], color: C.faulty,
        markArea: { silent: true, itemStyle: { color: C.label }, data: labelAreas } });
      series.push({ name: 'labelled faulty', type: 'line', xAxisIndex: 1, yAxisIndex: 1, data: [], color: C.faulty,
        markArea: { silent: true, itemStyle: { color: C.label }, data: labelAreas } });
    }
    if (faultAreas.length) {
      series.push({ name: 'injected fault', type: 'line', xAxisIndex: 0, yAxisIndex: 0, data: [], color: C.fault,
        markArea: { silent: false, itemStyle: { color: C.faultArea, borderColor: C.fault, borderWidth: 1, borderType: 'dashed' },
          label: { show: true, position: 'insideTopLeft', color: C.fault, fontSize: 11 }, data: faultAreas } });
    }
    if (dropAreas.length) {
      series.push({ name: 'dropout', type: 'line', xAxisIndex: 1, yAxisIndex: 1, data: [], color: '#777',
        markArea: { silent: true, itemStyle: { color: C.dropArea }, data: dropAreas } });
    }
    // The IMU channel's residual score (issue 16) on its own right-hand
    // axis: score / bin median / IMU threshold, flagging alone above 1.
    var yAxes = [
      merge({ type: 'value', gridIndex: 0, min: 0, nameGap: 40 }, axisName('speed (m/s)')),
      merge({ type: 'log', gridIndex: 1, nameGap: 62, min: input.score_axis_min, axisLabel: { formatter: fmtSci } }, axisName('score: power ≥ f_co ((m/s)²)'))
    ];
    var imu = input.imu_series;
    if (imu) {
      var ratio = [];
      for (k = 0; k < imu.t.length; ++k) ratio.push([imu.t[k], imu.ratio[k]]);
      yAxes.push(merge({ type: 'log', gridIndex: 1, position: 'right', nameGap: 46, axisLabel: { formatter: fmtSci }, splitLine: { show: false } },
        axisName('IMU residual / its threshold')));
      series.push({ name: 'IMU residual', type: 'line', xAxisIndex: 1, yAxisIndex: 2, data: ratio, showSymbol: false, color: C.faulty,
        lineStyle: { width: 1 }, markLine: { silent: true, symbol: 'none', lineStyle: { color: C.faulty, type: 'dotted' }, data: [{ yAxis: 1 }] } });
      legend.splice(2, 0, 'IMU residual');
    }
    drawLazy(div, {
      title: { text: input.name, left: 80, top: 2, textStyle: { fontSize: 13, fontWeight: 'normal' } },
      tooltip: { trigger: 'axis', axisPointer: { type: 'line' }, valueFormatter: function (v) { return fmt(v, 4); } },
      axisPointer: { link: [{ xAxisIndex: 'all' }] },
      legend: { top: 2, right: 10, data: legend },
      grid: [{ left: 80, right: imu ? 80 : 40, top: 44, height: '27%' }, { left: 80, right: imu ? 80 : 40, top: '43%', bottom: 96 }],
      dataZoom: [
        { type: 'inside', xAxisIndex: [0, 1], filterMode: 'none' },
        { type: 'slider', xAxisIndex: [0, 1], filterMode: 'none', bottom: 12, height: 22, labelFormatter: function (v) { return fmt(v, 5) + ' s'; } }
      ],
      xAxis: [
        { type: 'value', gridIndex: 0, min: input.t_start_s, max: input.t_end_s, axisLabel: { show: false } },
        merge({ type: 'value', gridIndex: 1, min: input.t_start_s, max: input.t_end_s, nameGap: 26, axisLabel: { formatter: timeLabel } }, axisName('time (s)'))
      ],
      yAxis: yAxes,
      series: series
    });
  }

  // ----------------------------------------------------------- spectrogram
  function spectrogram(input, i, parent) {
    var sp = input.spectrogram;
    var div = chartDiv(parent, 'chart-spectrogram-' + i, '');
    var spanS = sp.t.length > 1 ? sp.t[sp.t.length - 1] - sp.t[0] : 0;
    var digits = spanS >= 100 ? 0 : spanS >= 10 ? 1 : 2;
    var times = sp.t.map(function (t) { return t.toFixed(digits); });
    var freq = sp.freq_hz.map(function (f) { return fmt(f, 3); });
    var cells = [];
    var nf = freq.length;
    for (var c = 0; c < times.length; ++c)
      for (var f = 0; f < nf; ++f) {
        var v = sp.log10_psd[c * nf + f];
        if (v !== null) cells.push([c, f, v]);
      }
    var df = sp.freq_hz.length > 1 ? sp.freq_hz[1] - sp.freq_hz[0] : 1;
    var cut = sp.cutoff_hz.map(function (hz, c) { return hz === null ? [c, null, null] : [c, hz / df, hz]; });
    drawLazy(div, {
      title: { text: input.name, left: 80, top: 2, textStyle: { fontSize: 13, fontWeight: 'normal' } },
      tooltip: {
        formatter: function (p) {
          if (p.seriesType === 'line') return 't ' + times[p.value[0]] + ' s<br>cut-off ' + fmt(p.value[2]) + ' Hz';
          return 't ' + times[p.value[0]] + ' s, ' + freq[p.value[1]] + ' Hz<br>log10 PSD ' + fmt(p.value[2], 3);
        }
      },
      legend: { top: 2, right: 100, data: [{ name: 'learned cut-off f_co', icon: 'path://M0 4 L30 4 L30 6 L0 6 Z', itemStyle: { color: '#222' } }] },
      grid: { left: 80, right: 100, top: 36, bottom: 90 },
      dataZoom: [
        { type: 'inside', xAxisIndex: 0 },
        { type: 'slider', xAxisIndex: 0, bottom: 10, height: 22, labelFormatter: function (v) { return times[v] + ' s'; } }
      ],
      xAxis: merge({ type: 'category', data: times, nameGap: 28 }, axisName('time (s), column start')),
      yAxis: merge({ type: 'category', data: freq, nameGap: 45, axisLabel: { interval: Math.max(0, Math.ceil(nf / 12) - 1) } }, axisName('frequency (Hz)')),
      visualMap: {
        type: 'continuous', seriesIndex: 0, min: sp.log10_min, max: sp.log10_max, calculable: false,
        right: 8, top: 'middle', itemHeight: 220, precision: 1, text: colourBarText(sp.log10_min, sp.log10_max), textStyle: { lineHeight: 15, fontSize: 11 }, inRange: { color: SPECTRAL }
      },
      series: [
        { name: 'log10 PSD', type: 'heatmap', data: cells, progressive: 0 },
        { name: 'learned cut-off f_co', type: 'line', data: cut, showSymbol: false, step: 'middle', color: '#ffffff',
          lineStyle: { width: 2, color: '#ffffff', shadowColor: '#000', shadowBlur: 2 }, z: 5 }
      ]
    });
  }

  function inputs() {
    var s = section('view-timeline', 'Timeline of each input',
      'Top: speed |v| (min/max per display column, peaks kept). Bottom: the window score, the power above the cut-off ' +
      'of the window\'s speed bin, against the threshold (log axis); red: flagged intervals; orange: labelled faulty; ' +
      'purple: injected faults by name; with the IMU channel (the config\'s imu block and the input\'s IMU columns), ' +
      'the IMU residual score over its threshold on the right-hand axis (dotted: 1, where it flags alone). ' +
      'Drag the slider or scroll to zoom.');
    var g = section('view-spectrogram', 'Velocity spectrogram with the learned cut-off',
      'log10 of the window PSD ((m/s)²/Hz), the maximum over the windows of each time column; white: the cut-off ' +
      'f_co of the window\'s speed bin (the highest in the column).');
    data.inputs.forEach(function (input, i) {
      timeline(input, i, s);
      spectrogram(input, i, g);
    });
  }

  // ------------------------------------------------------------- PR curves
  function prCurves() {
    var pr = data.pr;
    var s = section('view-pr', 'Precision-recall curves',
      'Over the threshold, for the config\'s per-bin cut-offs and for fixed cut-offs, on the labelled windows of the inputs ' +
      '(unknown windows left out). Circles: F1-optimal thresholds; hexagons: the best recall with at most ' +
      pct(data.config.fp_rate) + ' false positives; star: the config\'s own threshold.');
    if (!pr.available) {
      emptyNote(s, 'chart-pr', 'No labelled windows in the inputs: no precision-recall curve. ' +
        '(Inputs need a label column or vx_true, vy_true, vz_true.)');
    } else {
      var div = chartDiv(s, 'chart-pr', 'tall');
      var series = [];
      var legend = [];
      pr.curves.forEach(function (c, k) {
        var col = C.curves[k % C.curves.length];
        var pts = c.recall.map(function (r, j) { return [r, c.precision[j]]; });
        var name = c.name + ' (AP ' + fmt(c.pr_auc, 3) + ')';
        legend.push(name);
        var marks = [];
        if (c.best_f1) marks.push({ name: 'F1-optimal', coord: [c.best_f1.recall, c.best_f1.precision], symbol: 'circle', symbolSize: 11,
          value: 'F1 ' + fmt(c.best_f1.f1, 3) + ' at ' + fmtSci(c.best_f1.threshold) });
        if (c.fp_point) marks.push({ name: 'FPR ≤ ' + pct(pr.fp_rate), coord: [c.fp_point.recall, c.fp_point.precision], symbol: HEXAGON, symbolSize: 13,
          value: 'FPR ' + pct(c.fp_point.false_positive_rate) + ' at ' + fmtSci(c.fp_point.threshold) });
        if (c.operating_point) marks.push({ name: 'config threshold', coord: [c.operating_point.recall, c.operating_point.precision], symbol: STAR, symbolSize: 20,
          itemStyle: { color: col, borderColor: '#111', borderWidth: 1.5 },
          value: 'threshold ' + fmtSci(c.operating_point.threshold) });
        series.push({
          name: name, type: 'line', data: pts, showSymbol: false, color: col, lineStyle: { width: c.primary ? 3 : 1.6 },
          markPoint: { data: marks, label: { show: false }, itemStyle: { color: col, borderColor: '#fff', borderWidth: 1 },
            tooltip: { formatter: function (p) { return p.name + '<br>' + p.value; } } }
        });
      });
      series.push({ name: 'F1-optimal', type: 'scatter', data: [], symbol: 'circle', color: '#444' });
      series.push({ name: 'FPR ≤ ' + pct(pr.fp_rate), type: 'scatter', data: [], symbol: HEXAGON, color: '#444' });
      series.push({ name: 'config threshold', type: 'scatter', data: [], symbol: STAR, color: '#444' });
      legend.push('F1-optimal', 'FPR ≤ ' + pct(pr.fp_rate), 'config threshold');
      draw(div, {
        tooltip: { trigger: 'item' },
        legend: { type: 'scroll', orient: 'vertical', right: 10, top: 30, data: legend },
        grid: { left: 70, right: 300, top: 30, bottom: 55 },
        xAxis: merge({ type: 'value', min: 0, max: 1, nameGap: 28 }, axisName('recall')),
        yAxis: merge({ type: 'value', min: 0, max: 1, nameGap: 45 }, axisName('precision')),
        series: series
      });
    }
    // Table I-style summary.
    var rows = data.table.rows;
    if (rows.length) {
      s.appendChild(el('h2', {}, 'Summary (Table I of the paper)'));
      s.appendChild(el('p', { 'class': 'note' }, data.table.source + ' Shaded: best PR-AUC; italic: cut-off and threshold set from healthy data only.'));
      var best = -1, bestAp = -Infinity;
      rows.forEach(function (r, k) { if (r.pr_auc > bestAp) { bestAp = r.pr_auc; best = k; } });
      table(s, [{ name: 'rule' }, { name: 'f_co (Hz)', num: 1 }, { name: 'threshold ((m/s)²)', num: 1 },
        { name: 'PR-AUC', num: 1 }, { name: 'precision', num: 1 }, { name: 'recall', num: 1 }],
        rows.map(function (r) {
          return [r.rule, r.cutoff_hz === null ? 'per bin' : fmt(r.cutoff_hz), fmtSci(r.threshold), fmt(r.pr_auc, 3), fmt(r.precision, 3), fmt(r.recall, 3)];
        }),
        function (k) { return (k === best ? 'best ' : '') + (rows[k].label_free ? 'labelfree' : ''); });
    }
    var ev = data.evaluation;
    if (ev) {
      s.appendChild(el('h2', {}, 'Evaluation (from ' + data.evaluation_path + ')'));
      var pairs = [];
      ['windows', 'positives', 'precision', 'recall', 'f1', 'false_positive_rate', 'pr_auc'].forEach(function (k) {
        if (ev[k] !== undefined) pairs.push([k.replace(/_/g, ' '), fmt(ev[k], 4)]);
      });
      if (ev.best_f1) pairs.push(['best F1', 'F1 ' + fmt(ev.best_f1.f1, 3) + ' (precision ' + fmt(ev.best_f1.precision, 3) +
        ', recall ' + fmt(ev.best_f1.recall, 3) + ') at ' + fmtSci(ev.best_f1.threshold) + ' (m/s)²']);
      if (ev.events) pairs.push(['events', ev.events.detected + ' of ' + ev.events.count + ' detected; latency median ' +
        fmt(ev.events.median_latency_s, 3) + ' s, p90 ' + fmt(ev.events.p90_latency_s, 3) + ' s']);
      kv(s, pairs);
    }
  }

  // ------------------------------------------------------------- run all
  function inkFraction(chart) {
    // Fraction of sampled pixels, over all of the chart's canvas layers,
    // that differ from the white background.
    var canvases = chart.getDom().querySelectorAll('canvas');
    if (!canvases.length) return 0;
    var w = canvases[0].width, h = canvases[0].height, n = 0, ink = 0;
    var layers = [];
    for (var i = 0; i < canvases.length; ++i) {
      if (canvases[i].width !== w || canvases[i].height !== h) continue;
      layers.push(canvases[i].getContext('2d').getImageData(0, 0, w, h).data);
    }
    for (var y = 0; y < h; y += 4)
      for (var x = 0; x < w; x += 4) {
        var o = 4 * (y * w + x);
        ++n;
        for (var l = 0; l < layers.length; ++l) {
          var img = layers[l];
          if (img[o + 3] > 0 && (img[o] < 245 || img[o + 1] < 245 || img[o + 2] < 245)) { ++ink; break; }
        }
      }
    return n ? ink / n : 0;
  }
  var status = document.getElementById('lostplot-status');
  var steps = [header, psdMaps, calibration, inputs, prCurves];
  var stepMs = [];
  steps.forEach(function (step) {
    var s0 = performance.now();
    try { step(); } catch (e) { window.lostplotStatus.errors.push(step.name + ': ' + (e && e.stack ? e.stack : e)); }
    stepMs.push(step.name + '=' + (performance.now() - s0).toFixed(0));
  });
  status.setAttribute('data-step-ms', stepMs.join(' '));
  window.addEventListener('resize', function () { charts.forEach(function (c) { c.chart.resize(); }); });
  var ms = performance.now();  // since navigation start
  status.setAttribute('data-script-ms', (ms - t0).toFixed(0));
  var inks = {};
  function updateStatus() {
    charts.forEach(function (c) { if (!(c.id in inks)) inks[c.id] = inkFraction(c.chart).toFixed(3); });
    status.setAttribute('data-charts', charts.map(function (c) { return c.id; }).join(' '));
    status.setAttribute('data-ink', charts.map(function (c) { return c.id + '=' + inks[c.id]; }).join(' '));
    status.setAttribute('data-pending', pending.map(function (d) { return d.id; }).join(' '));
    status.setAttribute('data-errors', st.errors.join(' | '));
    if (st.errors.length) status.setAttribute('data-state', 'error');
  }
  window.lostplotUpdateStatus = updateStatus;
  var st = window.lostplotStatus;
  updateStatus();
  status.setAttribute('data-render-ms', ms.toFixed(0));
  status.setAttribute('data-blocked', st.blocked.join(' | '));
  // Resources fetched other than inline data (there should be none).
  var fetched = performance.getEntriesByType('resource').filter(function (r) {
    return !/^(data|blob):/.test(r.name);
  });
  status.setAttribute('data-requests', String(fetched.length));
  if (fetched.length) st.errors.push('fetched: ' + fetched.map(function (r) { return r.name; }).join(' '));
  status.setAttribute('data-errors', st.errors.join(' | '));
  status.setAttribute('data-state', st.errors.length || st.blocked.length ? 'error' : 'ok');
  // Late errors and blocked requests still mark the page.
  window.addEventListener('error', function () { status.setAttribute('data-state', 'error'); status.setAttribute('data-errors', st.errors.join(' | ')); });
  document.addEventListener('securitypolicyviolation', function () { status.setAttribute('data-state', 'error'); status.setAttribute('data-blocked', st.blocked.join(' | ')); });
})();
