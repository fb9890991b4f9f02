// The dashboard's three charts, drawn with Chart.js (only the parts registered below are bundled).
// Every chart is drawn without animation so that what a screenshot or a test sees is final, and
// each has a text alternative (an aria-label summary and a data table built by the views).
import {
  BarController,
  BarElement,
  CategoryScale,
  Chart,
  Legend,
  LinearScale,
  LineElement,
  PointElement,
  ScatterController,
  Tooltip,
  type ChartConfiguration,
  type TooltipItem,
} from "chart.js";

Chart.register(
  BarController,
  BarElement,
  CategoryScale,
  LinearScale,
  ScatterController,
  LineElement,
  PointElement,
  Tooltip,
  Legend,
);
Chart.defaults.animation = false;
Chart.defaults.font.family = "system-ui, -apple-system, 'Segoe UI', Roboto, sans-serif";
Chart.defaults.color = "#1f2933";

// Colour-blind-safe qualitative colours (Okabe-Ito first, then Tableau's extras).
// Black and grey are left out: they read as text and grid lines.
const kPalette = [
  "#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#F0E442", "#8C564B",
  "#17BECF", "#BCBD22", "#9467BD", "#AEC7E8", "#FF9896", "#98DF8A", "#C49C94", "#F7B6D2",
];

// Label -> colour for one page, so that an activity has the same colour in every chart.
export class Colors {
  private readonly map = new Map<string, string>();

  constructor(labels: Iterable<string>) {
    for (const label of [...new Set(labels)].sort()) this.get(label);
  }

  get(label: string): string {
    let c = this.map.get(label);
    if (c === undefined) {
      c = kPalette[this.map.size % kPalette.length] as string;
      this.map.set(label, c);
    }
    return c;
  }
}

const live = new Set<Chart>();

// Destroys every chart drawn so far (before a view replaces the page).
export function destroyCharts(): void {
  for (const c of live) c.destroy();
  live.clear();
}

function draw(canvas: HTMLCanvasElement, config: ChartConfiguration): Chart {
  const chart = new Chart(canvas, config);
  live.add(chart);
  return chart;
}

// One interval of the timeline, in hours since the start of the local day.
export interface TimelineBar {
  row: "Context" | "Activity";
  label: string;
  startH: number;
  endH: number;
  text: string; // tooltip: "walking_normal 10:05–10:20 (15 min)"
}

// "HH:MM" of a fractional hour of the day.
function hourLabel(h: number): string {
  const minutes = Math.round(h * 60);
  return `${String(Math.floor(minutes / 60)).padStart(2, "0")}:${String(minutes % 60).padStart(2, "0")}`;
}

// Shows [lo, hi] hours of the timeline drawn by drawTimeline (ticks every 3 h for the whole day,
// automatic when zoomed in).
export function setTimelineWindow(chart: Chart, lo: number, hi: number, wholeDay: boolean): void {
  const x = chart.options.scales?.["x"] as { min?: number; max?: number; ticks?: { stepSize?: number } } | undefined;
  if (x === undefined) return;
  x.min = lo;
  x.max = hi;
  if (x.ticks !== undefined) x.ticks.stepSize = wholeDay ? 3 : undefined;
  chart.update();
}

// Activity bouts and context segments of one local day as two rows of floating bars over
// [0, dayHours] (24, or 23/25 on a DST change).
export function drawTimeline(
  canvas: HTMLCanvasElement,
  bars: TimelineBar[],
  dayHours: number,
  colors: Colors,
): Chart {
  const labels = [...new Set(bars.map((b) => `${b.row}\u0000${b.label}`))].sort();
  const datasets = labels.map((key) => {
    const [row, label] = key.split("\u0000") as [string, string];
    const mine = bars.filter((b) => b.row === row && b.label === label);
    return {
      label: `${row === "Context" ? "context" : "activity"}: ${label}`,
      data: mine.map((b) => ({ x: [b.startH, b.endH] as [number, number], y: row })),
      text: mine.map((b) => b.text),
      backgroundColor: colors.get(label),
      borderColor: colors.get(label),
      borderWidth: 0,
      minBarLength: 2,
      grouped: false,
      barPercentage: 0.8,
      categoryPercentage: 1.0,
    };
  });
  return draw(canvas, {
    type: "bar",
    data: { labels: ["Context", "Activity"], datasets: datasets as never },
    options: {
      indexAxis: "y",
      responsive: true,
      maintainAspectRatio: false,
      scales: {
        x: {
          type: "linear",
          min: 0,
          max: dayHours,
          ticks: { stepSize: 3, callback: (v) => hourLabel(Number(v)) },
          title: { display: true, text: "local time (patient's zone)" },
        },
        y: { type: "category", stacked: true },
      },
      plugins: {
        legend: { position: "bottom", labels: { boxWidth: 12 } },
        tooltip: {
          callbacks: {
            label: (item: TooltipItem<"bar">) =>
              ((item.dataset as unknown as { text: string[] }).text[item.dataIndex] ?? ""),
          },
        },
      },
    },
  });
}

// Minutes per activity on each of `days`, stacked.
export function drawWeek(
  canvas: HTMLCanvasElement,
  days: string[],
  minutes: Map<string, Map<string, number>>, // activity -> day -> minutes
  colors: Colors,
): Chart {
  const activities = [...minutes.keys()].sort();
  return draw(canvas, {
    type: "bar",
    data: {
      labels: days,
      datasets: activities.map((a) => ({
        label: a,
        data: days.map((d) => minutes.get(a)?.get(d) ?? 0),
        backgroundColor: colors.get(a),
      })),
    },
    options: {
      responsive: true,
      maintainAspectRatio: false,
      scales: {
        x: { stacked: true },
        y: { stacked: true, beginAtZero: true, title: { display: true, text: "minutes" } },
      },
      plugins: {
        legend: { position: "bottom", labels: { boxWidth: 12 } },
        tooltip: {
          callbacks: {
            label: (item: TooltipItem<"bar">) =>
              `${item.dataset.label ?? ""}: ${(item.parsed.y ?? 0).toFixed(1)} min`,
          },
        },
      },
    },
  });
}

// The top view (x, y) of a decimated path xyz = [x0, y0, z0, x1, ...] in metres, on axes of the
// same span so that the shape is not distorted.
export function drawTrajectory(canvas: HTMLCanvasElement, xyz: number[], color: string): Chart {
  const points: { x: number; y: number }[] = [];
  for (let i = 0; i + 2 < xyz.length; i += 3) points.push({ x: xyz[i] as number, y: xyz[i + 1] as number });
  const xs = points.map((p) => p.x);
  const ys = points.map((p) => p.y);
  const cx = (Math.min(...xs) + Math.max(...xs)) / 2;
  const cy = (Math.min(...ys) + Math.max(...ys)) / 2;
  const half = Math.max(0.5, (Math.max(...xs) - Math.min(...xs)) / 2, (Math.max(...ys) - Math.min(...ys)) / 2) * 1.1;
  const first = points[0];
  const last = points[points.length - 1];
  return draw(canvas, {
    type: "scatter",
    data: {
      datasets: [
        {
          label: "path",
          data: points,
          showLine: true,
          borderColor: color,
          backgroundColor: color,
          pointRadius: 0,
          borderWidth: 2,
        },
        {
          label: "start",
          data: first === undefined ? [] : [first],
          backgroundColor: "#009E73",
          pointRadius: 6,
          pointStyle: "circle",
        },
        {
          label: "end",
          data: last === undefined ? [] : [last],
          backgroundColor: "#D55E00",
          pointRadius: 6,
          pointStyle: "rectRot",
        },
      ],
    },
    options: {
      responsive: true,
      maintainAspectRatio: true,
      aspectRatio: 1,
      scales: {
        x: { type: "linear", min: cx - half, max: cx + half, title: { display: true, text: "x (m)" } },
        y: { type: "linear", min: cy - half, max: cy + half, title: { display: true, text: "y (m)" } },
      },
      plugins: { legend: { position: "bottom", labels: { boxWidth: 12 } } },
    },
  });
}
