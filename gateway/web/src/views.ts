// The dashboard's views. Each builds its whole content off-screen from API calls and returns it;
// app.ts mounts it (only if the user has not navigated away meanwhile) and then draws the charts.
import { Api, ApiError, toUs } from "./api";
import { Colors, drawTimeline, drawTrajectory, drawWeek, setTimelineWindow, type TimelineBar } from "./charts";
import { dataDetails, h, link, table } from "./dom";
import { href } from "./routes";
import {
  addDays,
  dayRangeMs,
  formatClock,
  formatDuration,
  formatLocal,
  isDay,
  isKnownZone,
  localDay,
} from "./time";
import type {
  ActivityBout,
  Alert,
  ContextInterval,
  DailySummary,
  GetDailySummariesResponse,
  GetTimelineResponse,
  ListAlertsResponse,
  ListPatientsResponse,
  PatientOverview,
  SessionDetail,
  WhoAmI,
} from "./types";

export interface View {
  title: string;
  node: Node;
  after?: () => void; // runs once `node` is in the document (charts need a laid-out canvas)
}

export interface Context {
  api: Api;
  me: WhoAmI;
}

// Bouts and sessions fetched for one patient page; more sessions than this are listed without
// detail.
const kMaxSessionDetails = 24;

// ---- shared pieces -------------------------------------------------------------------------

function zoneOf(zone: string | undefined): { zone: string; note: string } {
  const z = zone ?? "";
  if (isKnownZone(z)) return { zone: z, note: "" };
  return { zone: "UTC", note: `The patient's time zone "${z}" is unknown to this browser; times are shown in UTC.` };
}

function usToMs(us: unknown): number {
  return toUs(us as string | number | undefined) / 1000;
}

// The alert's human-readable message: the message field, else detail.message, else the detail.
function alertMessage(a: Alert): string {
  if (a.message) return a.message;
  const detail = a.detail ?? "";
  try {
    const parsed: unknown = JSON.parse(detail);
    if (typeof parsed === "object" && parsed !== null && typeof (parsed as { message?: unknown }).message === "string") {
      return (parsed as { message: string }).message;
    }
  } catch {
    // not JSON: show it as it is
  }
  return detail;
}

function alertRows(alerts: Alert[], withPatient: string | null): (Node | string)[][] {
  return alerts.map((a) => {
    const { zone } = zoneOf(a.timezone);
    const start = usToMs(a.evidence?.startUnixUs);
    const end = usToMs(a.evidence?.endUnixUs);
    const when = start > 0 ? `${formatLocal(start, zone)} (${zone})` : "—";
    const lasting = start > 0 && end > start ? formatDuration((end - start) / 1000) : "—";
    const row: (Node | string)[] = [
      h("span", { class: `alert-kind kind-${a.kind ?? "unknown"}` }, a.kind ?? "unknown"),
      a.severity ?? "—",
      a.state ?? "open",
      when,
      lasting,
      alertMessage(a),
    ];
    if (withPatient !== null && a.patientId !== undefined) {
      row.unshift(link(href.patient(withPatient, a.patientId), a.patientId));
    }
    return row;
  });
}

// The processing state of a session: the latest job's state when the gateway sends it.
function sessionStatus(d: SessionDetail): string {
  return d.jobState || d.status || "unknown";
}

function minutesByActivity(summary: DailySummary | undefined): Map<string, number> {
  const out = new Map<string, number>();
  for (const m of summary?.minutes ?? []) {
    const a = m.activity ?? "unknown";
    out.set(a, (out.get(a) ?? 0) + (m.minutes ?? 0));
  }
  return out;
}

function todayText(summary: DailySummary | undefined): string {
  const by = minutesByActivity(summary);
  const total = [...by.values()].reduce((s, v) => s + v, 0);
  if (total <= 0) return "nothing recorded today";
  const top = [...by.entries()]
    .sort((a, b) => b[1] - a[1])
    .slice(0, 3)
    .map(([a, m]) => `${a} ${formatDuration(m * 60)}`);
  return `${formatDuration(total * 60)}: ${top.join(", ")}${by.size > 3 ? ", …" : ""}`;
}

function section(title: string, id: string, ...children: (Node | string | null)[]): HTMLElement {
  return h("section", { "aria-labelledby": id, class: "card" }, h("h2", { id }, title), ...children);
}

// Patients of a study, cached briefly: the patient page needs the patient's zone and last upload,
// which only ListPatients carries.
const patientCache = new Map<string, { at: number; patients: PatientOverview[] }>();
const kPatientCacheMs = 60_000;

async function studyPatients(api: Api, study: string, fresh = false): Promise<PatientOverview[]> {
  const hit = patientCache.get(study);
  if (!fresh && hit !== undefined && Date.now() - hit.at < kPatientCacheMs) return hit.patients;
  const patients = await api.all<ListPatientsResponse, PatientOverview>(
    "ListPatients",
    { studyId: study },
    (r) => r.patients,
  );
  patientCache.set(study, { at: Date.now(), patients });
  return patients;
}

export function clearCaches(): void {
  patientCache.clear();
}

// ---- sign-in and home ----------------------------------------------------------------------

export function signInView(notice: string, onToken: (token: string) => Promise<void>): View {
  const input = h("input", {
    id: "token",
    name: "token",
    type: "password",
    autocomplete: "off",
    spellcheck: "false",
    required: true,
    "aria-describedby": "token-help",
  });
  const error = h("p", { id: "signin-error", class: "error", role: "alert", hidden: true });
  const button = h("button", { type: "submit" }, "Sign in");
  const form = h(
    "form",
    { class: "card signin", novalidate: true },
    h("h1", {}, "Sign in"),
    notice === "" ? null : h("p", { class: "notice", role: "status" }, notice),
    h("label", { for: "token" }, "Access token"),
    input,
    h("p", { id: "token-help", class: "help" }, "The token printed once by ", h("code", {}, "ambulo user add"), "."),
    error,
    button,
  );
  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    const token = input.value.trim();
    if (token === "") {
      error.textContent = "Enter your access token.";
      error.hidden = false;
      input.focus();
      return;
    }
    button.disabled = true;
    error.hidden = true;
    onToken(token)
      .catch((e: unknown) => {
        error.textContent =
          e instanceof ApiError && e.status === 401
            ? "This token was not accepted (mistyped, expired or disabled)."
            : `Sign-in failed: ${e instanceof Error ? e.message : String(e)}`;
        error.hidden = false;
        input.focus();
      })
      .finally(() => {
        button.disabled = false;
      });
  });
  return { title: "Sign in", node: form, after: () => input.focus() };
}

export function homeView(ctx: Context): View | string {
  const studies = ctx.me.studies ?? [];
  if (studies.length === 1) return href.study(studies[0] as string);
  return {
    title: "Studies",
    node: h(
      "div",
      {},
      h("h1", {}, "Your studies"),
      studies.length === 0
        ? h("p", { class: "empty" }, "Your account has access to no study yet. Ask an administrator to add you to one.")
        : h("ul", { class: "studies" }, studies.map((s) => h("li", {}, link(href.study(s), s)))),
    ),
  };
}

// ---- study ---------------------------------------------------------------------------------

export async function studyView(ctx: Context, study: string): Promise<View> {
  const [patients, alerts] = await Promise.all([
    studyPatients(ctx.api, study, true),
    ctx.api.all<ListAlertsResponse, Alert>("ListAlerts", { studyId: study, state: "open" }, (r) => r.alerts),
  ]);
  const sorted = [...patients].sort(
    (a, b) => (b.openAlerts?.length ?? 0) - (a.openAlerts?.length ?? 0) || (a.patientId ?? "").localeCompare(b.patientId ?? ""),
  );
  const rows = sorted.map((p) => {
    const { zone } = zoneOf(p.timezone);
    const last = usToMs(p.lastUploadUnixUs);
    const open = p.openAlerts ?? [];
    return [
      link(href.patient(study, p.patientId ?? ""), p.patientId ?? "?", { class: "patient-link" }),
      p.timezone ?? "—",
      last > 0 ? formatLocal(last, zone) : "never",
      todayText(p.today),
      open.length === 0
        ? "none"
        : h(
            "span",
            { class: "alert-count" },
            `${open.length}: ${[...new Set(open.map((a) => a.kind ?? "?"))].join(", ")}`,
          ),
    ];
  });
  const node = h(
    "div",
    {},
    h("h1", {}, `Study ${study}`),
    section(
      `Patients (${patients.length})`,
      "patients-h",
      patients.length === 0
        ? h("p", { class: "empty" }, "No patient is enrolled in this study yet.")
        : table(
            "Patients with open alerts first. Times are in each patient's zone.",
            ["Patient", "Time zone", "Last upload", "Today", "Open alerts"],
            rows,
            "data patients",
          ),
    ),
    section(
      `Open alerts (${alerts.length})`,
      "alerts-h",
      alerts.length === 0
        ? h("p", { class: "empty" }, "No open alert.")
        : table("Open alerts of the study", ["Patient", "Kind", "Severity", "State", "Since", "Lasting", "Detail"], alertRows(alerts, study), "data alerts"),
    ),
  );
  return { title: `Study ${study}`, node };
}

// ---- patient -------------------------------------------------------------------------------

interface DayData {
  bouts: ActivityBout[];
  contexts: ContextInterval[];
}

function sumDay(s: DailySummary | undefined): number {
  return [...minutesByActivity(s).values()].reduce((a, b) => a + b, 0);
}

export async function patientView(ctx: Context, study: string, patient: string, dayParam: string): Promise<View> {
  const patients = await studyPatients(ctx.api, study);
  const overview = patients.find((p) => p.patientId === patient);
  if (overview === undefined) {
    throw new ApiError(404, "NOT_FOUND", `patient ${patient} is not in study ${study}`);
  }
  const { zone, note } = zoneOf(overview.timezone);
  if (dayParam !== "" && !isDay(dayParam)) {
    throw new ApiError(400, "INVALID_ARGUMENT", `day: "${dayParam}" is not a date (YYYY-MM-DD)`);
  }
  const today = localDay(Date.now(), zone);
  let day = dayParam;
  let recent: DailySummary[] | null = null;
  if (day === "") {
    // The most recent day with data in the last 30, else today.
    recent = await ctx.api.all<GetDailySummariesResponse, DailySummary>(
      "GetDailySummaries",
      { patientId: patient, fromDay: addDays(today, -29), toDay: today },
      (r) => r.summaries,
    );
    const withData = recent.filter((s) => sumDay(s) > 0 && s.day !== undefined).map((s) => s.day as string);
    day = withData.sort().at(-1) ?? today;
  }
  const weekDays = Array.from({ length: 7 }, (_, i) => addDays(day, i - 6));
  const [startMs, endMs] = dayRangeMs(day, zone);
  const [timeline, week, alerts] = await Promise.all([
    (async (): Promise<DayData> => {
      const bouts: ActivityBout[] = [];
      const contexts: ContextInterval[] = [];
      let token = "";
      for (let n = 0; n < 200; ++n) {
        const r = await ctx.api.call<GetTimelineResponse>("GetTimeline", {
          patientId: patient,
          range: { startUnixUs: String(startMs * 1000), endUnixUs: String(endMs * 1000) },
          page: { pageSize: 1000, pageToken: token },
        });
        bouts.push(...(r.bouts ?? []));
        contexts.push(...(r.contexts ?? []));
        token = r.page?.nextPageToken ?? "";
        if (token === "") return { bouts, contexts };
      }
      throw new ApiError(0, "OUT_OF_RANGE", "GetTimeline: more than 200 pages");
    })(),
    ctx.api.all<GetDailySummariesResponse, DailySummary>(
      "GetDailySummaries",
      { patientId: patient, fromDay: weekDays[0], toDay: day },
      (r) => r.summaries,
    ),
    ctx.api.all<ListAlertsResponse, Alert>("ListAlerts", { studyId: study, patientId: patient }, (r) => r.alerts),
  ]);

  const dayHours = (endMs - startMs) / 3_600_000;
  const toH = (us: unknown): number => Math.min(dayHours, Math.max(0, (usToMs(us) - startMs) / 3_600_000));
  const span = (s: unknown, e: unknown): string =>
    `${formatClock(Math.max(startMs, usToMs(s)), zone)}–${formatClock(Math.min(endMs, usToMs(e)), zone)}`;
  const bars: TimelineBar[] = [];
  for (const c of timeline.contexts) {
    const label = c.context ?? "unknown";
    bars.push({
      row: "Context",
      label,
      startH: toH(c.startUnixUs),
      endH: toH(c.endUnixUs),
      text: `${label} ${span(c.startUnixUs, c.endUnixUs)} (${formatDuration((usToMs(c.endUnixUs) - usToMs(c.startUnixUs)) / 1000)})`,
    });
  }
  for (const b of timeline.bouts) {
    const label = b.activity ?? "unknown";
    bars.push({
      row: "Activity",
      label,
      startH: toH(b.startUnixUs),
      endH: toH(b.endUnixUs),
      text: `${label} ${span(b.startUnixUs, b.endUnixUs)} (${formatDuration((usToMs(b.endUnixUs) - usToMs(b.startUnixUs)) / 1000)})`,
    });
  }

  // Week: activity -> day -> minutes (summed over contexts).
  const byDay = new Map(week.filter((s) => s.day !== undefined).map((s) => [s.day as string, s]));
  const weekMinutes = new Map<string, Map<string, number>>();
  for (const d of weekDays) {
    for (const [a, m] of minutesByActivity(byDay.get(d))) {
      if (!weekMinutes.has(a)) weekMinutes.set(a, new Map());
      weekMinutes.get(a)?.set(d, m);
    }
  }
  const colors = new Colors([
    ...bars.map((b) => b.label),
    ...weekMinutes.keys(),
  ]);

  // Sessions touched by this day's results.
  const sessionIds = [...new Set([...timeline.bouts, ...timeline.contexts].map((x) => x.sessionId ?? "").filter((s) => s !== ""))];
  const details = await Promise.all(
    sessionIds.slice(0, kMaxSessionDetails).map((id) =>
      ctx.api.call<SessionDetail>("GetSession", { sessionId: id }).catch((e: unknown) => e as Error),
    ),
  );

  const timelineCanvas = h("canvas", {
    id: "timeline-chart",
    role: "img",
    "aria-label": `Timeline of ${day}: ${timeline.bouts.length} activity bouts and ${timeline.contexts.length} context segments`,
  });
  // Sessions are often minutes long: the timeline can zoom to the hours that have results.
  const fit: [number, number] =
    bars.length === 0
      ? [0, dayHours]
      : [
          Math.max(0, Math.floor(Math.min(...bars.map((b) => b.startH)))),
          Math.min(dayHours, Math.ceil(Math.max(...bars.map((b) => b.endH)))),
        ];
  if (fit[1] - fit[0] < 1) fit[1] = Math.min(dayHours, fit[0] + 1);
  const zoomButton = h(
    "button",
    { type: "button", id: "timeline-zoom", class: "secondary", "aria-pressed": "false", "aria-controls": "timeline-chart" },
    "Zoom to the recorded hours",
  );
  const weekCanvas = h("canvas", {
    id: "week-chart",
    role: "img",
    "aria-label": `Minutes per activity from ${weekDays[0]} to ${day}`,
  });
  const dayNav = h(
    "nav",
    { class: "day-nav", "aria-label": "Day" },
    link(href.patient(study, patient, addDays(day, -1)), "← previous day", { rel: "prev" }),
    h(
      "form",
      {
        class: "day-form",
        onsubmit: ((ev: Event) => {
          ev.preventDefault();
          const v = (document.getElementById("day-input") as HTMLInputElement | null)?.value ?? "";
          if (isDay(v)) location.hash = href.patient(study, patient, v);
        }) as EventListener,
      },
      h("label", { for: "day-input" }, "Day"),
      h("input", { id: "day-input", type: "date", value: day }),
      h("button", { type: "submit" }, "Show"),
    ),
    link(href.patient(study, patient, addDays(day, 1)), "next day →", { rel: "next" }),
    day === today ? null : link(href.patient(study, patient, today), "today"),
  );

  const boutRows = timeline.bouts.map((b) => [
    formatClock(usToMs(b.startUnixUs), zone),
    formatClock(usToMs(b.endUnixUs), zone),
    b.activity ?? "unknown",
    b.context ?? "",
    (b.confidence ?? 0).toFixed(2),
    b.sessionId ?? "",
  ]);
  const contextRows = timeline.contexts.map((c) => [
    formatClock(usToMs(c.startUnixUs), zone),
    formatClock(usToMs(c.endUnixUs), zone),
    c.context ?? "unknown",
    (c.confidence ?? 0).toFixed(2),
  ]);
  const weekActivities = [...weekMinutes.keys()].sort();
  const weekRows = weekDays.map((d) => [
    d,
    ...weekActivities.map((a) => (weekMinutes.get(a)?.get(d) ?? 0).toFixed(1)),
    [...weekActivities].reduce((s, a) => s + (weekMinutes.get(a)?.get(d) ?? 0), 0).toFixed(1),
  ]);
  const weekTotal = weekRows.reduce((s, r) => s + Number(r[r.length - 1]), 0);

  const sessionRows = sessionIds.map((id, i) => {
    const d = details[i];
    const trajectories = d instanceof Error || d === undefined ? 0 : (d.trajectories ?? []).length;
    const status = d === undefined ? "not loaded" : d instanceof Error ? `error: ${d.message}` : sessionStatus(d);
    const times =
      d === undefined || d instanceof Error
        ? "—"
        : `${formatClock(usToMs(d.startUnixUs), zone)}–${formatClock(usToMs(d.endUnixUs), zone)}`;
    return [
      link(href.session(study, patient, id), id, { class: "session-link" }),
      times,
      status,
      trajectories === 0 ? "none" : `${trajectories}`,
    ];
  });

  const lastUpload = usToMs(overview.lastUploadUnixUs);
  const node = h(
    "div",
    { class: "patient", "data-patient": patient, "data-day": day },
    h("p", { class: "crumbs" }, link(href.study(study), `Study ${study}`), " › ", patient),
    h("h1", {}, `Patient ${patient}`),
    h(
      "p",
      { class: "meta" },
      `Time zone ${zone} · last upload ${lastUpload > 0 ? formatLocal(lastUpload, zone) : "never"} · ${
        (overview.openAlerts ?? []).length
      } open alert(s)`,
    ),
    note === "" ? null : h("p", { class: "notice", role: "status" }, note),
    dayNav,
    section(
      `Day ${day}`,
      "day-h",
      h(
        "p",
        { class: "summary", id: "day-summary" },
        `${timeline.bouts.length} activity bouts, ${timeline.contexts.length} context segments.`,
      ),
      bars.length === 0
        ? h("p", { class: "empty", id: "timeline-empty" }, "No activity or context results for this day.")
        : h(
            "figure",
            { class: "chart timeline" },
            h("div", { class: "chart-tools" }, zoomButton),
            h("div", { class: "canvas-box" }, timelineCanvas),
          ),
      bars.length === 0
        ? null
        : dataDetails(
            "Timeline as tables",
            h(
              "div",
              {},
              table("Activity bouts", ["Start", "End", "Activity", "Context", "Confidence", "Session"], boutRows, "data bouts"),
              table("Context segments", ["Start", "End", "Context", "Confidence"], contextRows, "data contexts"),
            ),
          ),
    ),
    section(
      `Week ${weekDays[0]} – ${day}`,
      "week-h",
      weekTotal <= 0
        ? h("p", { class: "empty", id: "week-empty" }, "No daily summary for these days.")
        : h("figure", { class: "chart week" }, h("div", { class: "canvas-box" }, weekCanvas)),
      weekTotal <= 0
        ? null
        : dataDetails(
            "Week as a table (minutes)",
            table("Minutes per activity per day", ["Day", ...weekActivities, "Total"], weekRows, "data week"),
          ),
    ),
    section(
      `Alerts (${alerts.length})`,
      "palerts-h",
      alerts.length === 0
        ? h("p", { class: "empty" }, "No alert for this patient.")
        : table("Alerts of the patient", ["Kind", "Severity", "State", "Since", "Lasting", "Detail"], alertRows(alerts, null), "data alerts"),
    ),
    section(
      `Sessions on ${day} (${sessionIds.length})`,
      "sessions-h",
      sessionIds.length === 0
        ? h("p", { class: "empty" }, "No processed session on this day.")
        : table("Sessions with results on this day", ["Session", "Time", "Status", "Trajectories"], sessionRows, "data sessions"),
      sessionIds.length > kMaxSessionDetails
        ? h("p", { class: "help" }, `Details are shown for the first ${kMaxSessionDetails} sessions.`)
        : null,
    ),
  );
  return {
    title: `Patient ${patient} · ${day}`,
    node,
    after: () => {
      if (bars.length > 0) {
        const chart = drawTimeline(timelineCanvas, bars, dayHours, colors);
        zoomButton.addEventListener("click", () => {
          const zoom = zoomButton.getAttribute("aria-pressed") !== "true";
          const [lo, hi] = zoom ? fit : [0, dayHours];
          setTimelineWindow(chart, lo, hi, !zoom);
          zoomButton.setAttribute("aria-pressed", String(zoom));
          zoomButton.textContent = zoom ? "Show the whole day" : "Zoom to the recorded hours";
        });
      }
      if (weekTotal > 0) drawWeek(weekCanvas, weekDays, weekMinutes, colors);
    },
  };
}

// ---- session -------------------------------------------------------------------------------

export async function sessionView(ctx: Context, study: string, patient: string, session: string): Promise<View> {
  const d = await ctx.api.call<SessionDetail>("GetSession", { sessionId: session });
  const { zone, note } = zoneOf(d.timezone);
  const start = usToMs(d.startUnixUs);
  const end = usToMs(d.endUnixUs);
  const trajectories = (d.trajectories ?? []).filter((t) => (t.xyzM ?? []).length >= 3);
  const canvases = trajectories.map((t, i) =>
    h("canvas", {
      id: `trajectory-chart-${i}`,
      class: "trajectory-chart",
      role: "img",
      "aria-label": `Top view of the path of sensor ${t.sensorId ?? "?"}: ${((t.xyzM ?? []).length / 3) | 0} points, ${(t.distanceM ?? 0).toFixed(2)} m`,
    }),
  );
  const colors = new Colors(trajectories.map((t) => t.sensorId ?? ""));
  const day = start > 0 ? localDay(start, zone) : "";
  const node = h(
    "div",
    { class: "session", "data-session": session },
    h(
      "p",
      { class: "crumbs" },
      link(href.study(study), `Study ${study}`),
      " › ",
      link(href.patient(study, patient, day), patient),
      " › session",
    ),
    h("h1", {}, `Session ${session}`),
    h(
      "p",
      { class: "meta" },
      `${start > 0 ? formatLocal(start, zone) : "?"} – ${end > 0 ? formatClock(end, zone) : "?"} (${zone}) · status `,
      h("strong", { class: `status status-${sessionStatus(d)}` }, sessionStatus(d)),
    ),
    note === "" ? null : h("p", { class: "notice", role: "status" }, note),
    d.jobError ? h("p", { class: "error", role: "alert" }, `Processing error: ${d.jobError}`) : null,
    section(
      "Data quality",
      "quality-h",
      (d.quality ?? []).length === 0
        ? h("p", { class: "empty" }, "No quality record.")
        : table(
            "Streams of the session",
            ["Stream", "Frames", "Nominal Hz", "Effective Hz", "Gaps", "Longest gap (s)"],
            (d.quality ?? []).map((q) => [
              q.stream ?? "",
              String(q.frames ?? 0),
              (q.nominalRateHz ?? 0).toFixed(1),
              (q.effectiveRateHz ?? 0).toFixed(1),
              String(q.gaps ?? 0),
              (q.longestGapS ?? 0).toFixed(2),
            ]),
          ),
    ),
    section(
      "Calibration",
      "calib-h",
      (d.calibrations ?? []).length === 0
        ? h("p", { class: "empty" }, "No calibration (the session had no camera frames, or none succeeded).")
        : table(
            "IMU-to-body calibrations",
            ["Sensor", "Method", "Status", "Angle (°)", "Residual (°)"],
            (d.calibrations ?? []).map((c) => [
              c.sensorId ?? "",
              c.method ?? "",
              c.status ?? "",
              (c.angleDeg ?? 0).toFixed(2),
              (c.residualDeg ?? 0).toFixed(2),
            ]),
          ),
    ),
    section(
      `Trajectories (${trajectories.length})`,
      "traj-h",
      trajectories.length === 0
        ? h("p", { class: "empty", id: "trajectory-empty" }, "This session has no trajectory.")
        : h(
            "div",
            { class: "trajectories" },
            trajectories.map((t, i) =>
              h(
                "figure",
                { class: "chart trajectory" },
                h("div", { class: "canvas-box square" }, canvases[i] as HTMLCanvasElement),
                h(
                  "figcaption",
                  {},
                  `${t.sensorId ?? "?"} (${t.method ?? "?"}): ${(t.distanceM ?? 0).toFixed(2)} m travelled, ends at (${(t.finalPositionM ?? [])
                    .map((v) => v.toFixed(2))
                    .join(", ")}) m`,
                ),
              ),
            ),
          ),
    ),
  );
  return {
    title: `Session ${session}`,
    node,
    after: () => {
      trajectories.forEach((t, i) => drawTrajectory(canvases[i] as HTMLCanvasElement, t.xyzM ?? [], colors.get(t.sensorId ?? "")));
    },
  };
}
