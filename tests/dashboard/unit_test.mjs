// Unit tests of the dashboard's pure modules (calendar math in a zone, routes), run with node's
// test runner on the TypeScript sources bundled by esbuild from the dashboard's node_modules:
//   AMBULO_NODE_MODULES=<build>/gateway/web/npm/node_modules node --test unit_test.mjs
import assert from "node:assert/strict";
import { mkdtempSync, writeFileSync } from "node:fs";
import { createRequire } from "node:module";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { test } from "node:test";
import { fileURLToPath, pathToFileURL } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const modules = process.env.AMBULO_NODE_MODULES;
assert.ok(modules, "set AMBULO_NODE_MODULES to the dashboard's node_modules");
const esbuild = createRequire(join(modules, "noop.js"))("esbuild");

async function load(source) {
  const out = join(mkdtempSync(join(tmpdir(), "ambulo-dashboard-unit-")), "module.mjs");
  const r = await esbuild.build({ entryPoints: [source], bundle: true, format: "esm", write: false, platform: "neutral" });
  writeFileSync(out, r.outputFiles[0].text);
  return import(pathToFileURL(out).href);
}

const src = join(here, "../../gateway/web/src");
const time = await load(join(src, "time.ts"));
const routes = await load(join(src, "routes.ts"));
const H = 3_600_000;

test("a local day is 24 h, 23 h when DST starts and 25 h when it ends", () => {
  const la = "America/Los_Angeles";
  const [s, e] = time.dayRangeMs("2026-06-15", la);
  assert.equal(s, Date.UTC(2026, 5, 15, 7)); // PDT = UTC-7
  assert.equal(e - s, 24 * H);
  const [s2, e2] = time.dayRangeMs("2026-03-08", la);
  assert.equal(s2, Date.UTC(2026, 2, 8, 8)); // still PST at midnight
  assert.equal(e2 - s2, 23 * H);
  const [s3, e3] = time.dayRangeMs("2026-11-01", la);
  assert.equal(s3, Date.UTC(2026, 10, 1, 7));
  assert.equal(e3 - s3, 25 * H);
  const [s4, e4] = time.dayRangeMs("2026-12-12", "UTC");
  assert.deepEqual([s4, e4], [Date.UTC(2026, 11, 12), Date.UTC(2026, 11, 13)]);
});

test("a day that starts after a skipped midnight begins at 01:00", () => {
  // America/Santiago moved clocks from 00:00 to 01:00 on 2026-09-06.
  const start = time.dayStartMs("2026-09-06", "America/Santiago");
  assert.equal(time.localDay(start, "America/Santiago"), "2026-09-06");
  assert.equal(time.localDay(start - 1, "America/Santiago"), "2026-09-05");
});

test("the local day of an instant depends on the zone", () => {
  const t = Date.UTC(2026, 11, 13, 5, 30); // 21:30 on the 12th in Los Angeles
  assert.equal(time.localDay(t, "UTC"), "2026-12-13");
  assert.equal(time.localDay(t, "America/Los_Angeles"), "2026-12-12");
  assert.equal(time.formatLocal(t, "America/Los_Angeles"), "2026-12-12 21:30");
  assert.equal(time.formatClock(t, "Asia/Kolkata"), "11:00:00");
});

test("days add across months, years and leap days", () => {
  assert.equal(time.addDays("2026-12-31", 1), "2027-01-01");
  assert.equal(time.addDays("2028-03-01", -1), "2028-02-29");
  assert.equal(time.addDays("2026-12-13", -6), "2026-12-07");
});

test("dates and zones are validated, not guessed", () => {
  assert.equal(time.isDay("2026-02-28"), true);
  assert.equal(time.isDay("2026-02-30"), false);
  assert.equal(time.isDay("2026-2-3"), false);
  assert.throws(() => time.dayStartMs("yesterday", "UTC"), RangeError);
  assert.equal(time.isKnownZone("Europe/Berlin"), true);
  assert.equal(time.isKnownZone("Mars/Olympus"), false);
  assert.equal(time.isKnownZone(""), false);
});

test("durations read as a clinician writes them", () => {
  assert.equal(time.formatDuration(0), "0 min");
  assert.equal(time.formatDuration(40), "40 s");
  assert.equal(time.formatDuration(12 * 60), "12 min");
  assert.equal(time.formatDuration(3900), "1 h 05 min");
});

test("routes round-trip ids with reserved characters", () => {
  const study = "ward 7/α";
  const patient = "P#1?x";
  assert.deepEqual(routes.parseRoute(routes.href.study(study)), { name: "study", study });
  assert.deepEqual(routes.parseRoute(routes.href.patient(study, patient, "2026-12-12")), {
    name: "patient",
    study,
    patient,
    day: "2026-12-12",
  });
  assert.deepEqual(routes.parseRoute(routes.href.session(study, patient, "abc")), {
    name: "session",
    study,
    patient,
    session: "abc",
  });
  assert.deepEqual(routes.parseRoute(""), { name: "home" });
  assert.deepEqual(routes.parseRoute("#/signin"), { name: "signin" });
  assert.equal(routes.parseRoute("#/study").name, "unknown");
  assert.equal(routes.parseRoute("#/study/%E0%A4%A").name, "unknown");
});
