// A small bar chart on a canvas: wall time per subgoal (solved green, failed red), n_h above.

/** Draw `bars` = [{subgoal, seconds, solved, n_h}] into `canvas`. */
export function drawSubgoalChart(canvas, bars) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth || 600;
  const hgt = canvas.clientHeight || 220;
  canvas.width = Math.round(w * dpr);
  canvas.height = Math.round(hgt * dpr);
  canvas.dataset.bars = String(bars.length);
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, hgt);
  const left = 52, right = 12, top = 14, bottom = 28;
  const plotW = w - left - right, plotH = hgt - top - bottom;
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillStyle = "#5d6678";
  if (!bars.length) {
    ctx.fillText("The time of each subgoal appears here as the planner solves them.", left, top + plotH / 2);
    return;
  }
  const max = niceMax(Math.max(...bars.map((b) => b.seconds)));
  // Axis and grid.
  ctx.strokeStyle = "#d9dde5";
  ctx.lineWidth = 1;
  for (let i = 0; i <= 4; i++) {
    const y = top + plotH - (plotH * i) / 4;
    ctx.beginPath(); ctx.moveTo(left, y); ctx.lineTo(left + plotW, y); ctx.stroke();
    ctx.fillText(fmt((max * i) / 4), 4, y + 4);
  }
  const n = bars.length;
  const slot = plotW / n;
  const bw = Math.max(1, Math.min(24, slot * 0.8));
  let lastNh = null;
  bars.forEach((b, i) => {
    const x = left + i * slot + (slot - bw) / 2;
    const bh = (b.seconds / max) * plotH;
    ctx.fillStyle = b.solved ? "#2e9e5a" : "#c73a45";
    ctx.fillRect(x, top + plotH - bh, bw, bh);
    if (b.n_h !== null && b.n_h !== undefined && b.n_h !== lastNh && slot > 6) {
      ctx.fillStyle = "#1f4f82";
      ctx.fillText(`n_h ${b.n_h}`, x, top + 10);
      lastNh = b.n_h;
    }
  });
  ctx.fillStyle = "#5d6678";
  ctx.fillText(`subgoal 0 … ${bars[n - 1].subgoal}`, left, hgt - 8);
  ctx.textAlign = "right";
  ctx.fillText("seconds per subgoal", left + plotW, hgt - 8);
  ctx.textAlign = "left";
}

function niceMax(v) {
  if (!(v > 0)) return 1;
  const p = Math.pow(10, Math.floor(Math.log10(v)));
  for (const m of [1, 2, 2.5, 5, 10]) if (v <= m * p) return m * p;
  return 10 * p;
}

function fmt(s) {
  if (s >= 60) return `${(s / 60).toFixed(s >= 600 ? 0 : 1)} min`;
  if (s >= 10) return `${s.toFixed(0)} s`;
  return `${s.toFixed(1)} s`;
}
