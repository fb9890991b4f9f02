// Drives the dashboard in headless Chromium (Debian's `chromium` through playwright-core) for
// dashboard_browser_test, and reports what the page rendered as JSON. It waits for the views and
// records observations; the C++ test compares them with the query API. A view that never
// appears is a failure here (exit 1, with failure.png in the output directory).
//
//   node drive.mjs <config.json>
// config: {baseUrl, token, badToken, study, forbiddenStudy, patient, trajectorySession,
//          chromium, nodeModules, outDir}
import { readFileSync, writeFileSync } from "node:fs";
import { createRequire } from "node:module";
import { join } from "node:path";

const config = JSON.parse(readFileSync(process.argv[2], "utf8"));
const require = createRequire(join(config.nodeModules, "noop.js"));
const { chromium } = require("playwright-core");

const kTimeoutMs = 30_000;
const result = { steps: [], pageErrors: [], consoleErrors: [] };

function step(name) {
  result.steps.push({ name, atMs: Math.round(performance.now()) });
  process.stderr.write(`drive: ${name}\n`);
}

// Pixels of a canvas that a chart coloured in: opaque and saturated (so not the white
// background, grey grid lines or black text).
async function canvasStats(page, selector) {
  return page.$eval(selector, (canvas) => {
    const c = canvas.getContext("2d");
    const { width, height } = canvas;
    const data = c.getImageData(0, 0, width, height).data;
    let colored = 0;
    const colors = new Set();
    for (let i = 0; i < data.length; i += 4) {
      const [r, g, b, a] = [data[i], data[i + 1], data[i + 2], data[i + 3]];
      if (a < 200) continue;
      if (Math.max(r, g, b) - Math.min(r, g, b) < 60) continue;
      ++colored;
      colors.add(((r >> 4) << 8) | ((g >> 4) << 4) | (b >> 4));
    }
    return { width, height, colored, distinctColors: colors.size };
  });
}

async function tableRows(page, selector) {
  return page.$$eval(`${selector} tbody tr`, (rows) =>
    rows.map((r) => [...r.querySelectorAll("th, td")].map((c) => (c.textContent ?? "").trim())),
  );
}

async function settled(page) {
  await page.waitForSelector("main[aria-busy=false]", { timeout: kTimeoutMs });
}

const browser = await chromium.launch({
  executablePath: config.chromium,
  headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
});
const page = await browser.newPage({ viewport: { width: 1280, height: 1000 } });
page.on("pageerror", (e) => result.pageErrors.push(String(e)));
page.on("console", (m) => {
  if (m.type() === "error") result.consoleErrors.push(m.text());
});
page.setDefaultTimeout(kTimeoutMs);

try {
  step("open");
  await page.goto(config.baseUrl, { waitUntil: "load" });
  await page.waitForSelector("#token");
  result.signinTitle = await page.title();

  step("wrong token");
  await page.fill("#token", config.badToken);
  await page.click("form.signin button[type=submit]");
  await page.waitForSelector("#signin-error:not([hidden])");
  result.badTokenMessage = (await page.textContent("#signin-error")).trim();

  step("sign in");
  await page.fill("#token", config.token);
  await page.click("form.signin button[type=submit]");
  await page.waitForSelector("table.patients");
  await settled(page);
  result.who = (await page.textContent("#who")).trim();
  result.studyHeading = (await page.textContent("main h1")).trim();
  result.patients = await tableRows(page, "table.patients");
  await page.screenshot({ path: join(config.outDir, "study.png"), fullPage: true });

  step("open patient");
  await page.click(`a.patient-link:text-is("${config.patient}")`);
  await page.waitForSelector(`.patient[data-patient="${config.patient}"]`);
  await settled(page);
  result.patientHash = await page.evaluate(() => location.hash);
  result.day = await page.getAttribute(".patient", "data-day");
  result.daySummary = (await page.textContent("#day-summary")).trim();
  result.timelineDrawn = (await page.$("#timeline-chart")) !== null;
  result.weekDrawn = (await page.$("#week-chart")) !== null;
  result.bouts = await tableRows(page, "table.bouts");
  result.contexts = await tableRows(page, "table.contexts");
  result.week = await tableRows(page, "table.week");
  result.weekHeader = await page.$$eval("table.week thead th", (ths) => ths.map((t) => (t.textContent ?? "").trim()));
  result.sessions = await tableRows(page, "table.sessions");
  if (result.timelineDrawn) {
    result.timelineCanvas = await canvasStats(page, "#timeline-chart");
    result.timelineLabel = await page.getAttribute("#timeline-chart", "aria-label");
  }
  if (result.weekDrawn) result.weekCanvas = await canvasStats(page, "#week-chart");
  if (result.timelineDrawn) {
    // Zoomed to the recorded hours, the same bars cover more pixels.
    await page.click("#timeline-zoom");
    await page.waitForSelector('#timeline-zoom[aria-pressed="true"]');
    result.timelineZoomedCanvas = await canvasStats(page, "#timeline-chart");
  }
  await page.screenshot({ path: join(config.outDir, "patient.png"), fullPage: true });

  step("open session");
  const withTrajectory = result.sessions.findIndex((r) => r[3] !== undefined && r[3] !== "none");
  result.sessionOpened = null;
  if (result.sessions.length > 0) {
    const index = withTrajectory >= 0 ? withTrajectory : 0;
    const id = result.sessions[index][0];
    await page.click(`a.session-link:text-is("${id}")`);
    await page.waitForSelector(`.session[data-session="${id}"]`);
    await settled(page);
    result.sessionOpened = id;
    result.sessionStatus = (await page.textContent(".session .status")).trim();
    result.trajectoryCharts = await page.$$eval("canvas.trajectory-chart", (cs) => cs.length);
    if (result.trajectoryCharts > 0) result.trajectoryCanvas = await canvasStats(page, "canvas.trajectory-chart");
    await page.screenshot({ path: join(config.outDir, "session.png"), fullPage: true });
  }

  if (config.trajectorySession) {
    step("open the session with a trajectory");
    await page.evaluate(
      ([st, p, id]) => {
        location.hash = `#/study/${encodeURIComponent(st)}/patient/${encodeURIComponent(p)}/session/${encodeURIComponent(id)}`;
      },
      [config.study, config.patient, config.trajectorySession],
    );
    await page.waitForSelector(`.session[data-session="${config.trajectorySession}"]`);
    await settled(page);
    result.trajectorySessionCharts = await page.$$eval("canvas.trajectory-chart", (cs) => cs.length);
    result.trajectorySessionLabel =
      result.trajectorySessionCharts > 0 ? await page.getAttribute("canvas.trajectory-chart", "aria-label") : "";
    if (result.trajectorySessionCharts > 0) {
      result.trajectorySessionCanvas = await canvasStats(page, "canvas.trajectory-chart");
    }
    await page.screenshot({ path: join(config.outDir, "trajectory.png"), fullPage: true });
  }

  step("study without access");
  await page.evaluate((s) => {
    location.hash = `#/study/${encodeURIComponent(s)}`;
  }, config.forbiddenStudy);
  await page.waitForSelector("#error");
  await settled(page);
  result.forbiddenCode = await page.getAttribute("#error", "data-code");
  result.forbiddenHeading = (await page.textContent("#error h1")).trim();
  await page.screenshot({ path: join(config.outDir, "forbidden.png"), fullPage: true });

  step("token no longer accepted");
  // As if the token had been disabled since the sign-in: the stored token is refused on reload.
  await page.evaluate(
    ([t, s]) => {
      sessionStorage.setItem("ambulo.token", t);
      history.replaceState(null, "", `#/study/${encodeURIComponent(s)}`);
    },
    [config.badToken, config.study],
  );
  await page.reload({ waitUntil: "load" });
  await page.waitForSelector("#token");
  result.expiredHash = await page.evaluate(() => location.hash);
  result.expiredNotice = ((await page.textContent("form.signin .notice")) ?? "").trim();
  step("done");
} catch (e) {
  result.failure = String(e && e.stack ? e.stack : e);
  await page.screenshot({ path: join(config.outDir, "failure.png"), fullPage: true }).catch(() => {});
} finally {
  await browser.close();
}
writeFileSync(join(config.outDir, "result.json"), JSON.stringify(result, null, 2));
process.stdout.write(JSON.stringify(result));
process.exit(result.failure === undefined ? 0 : 1);
