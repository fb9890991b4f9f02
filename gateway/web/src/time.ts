// Calendar math in a patient's IANA time zone, with the browser's Intl database (no library).
// A "day" is a local date "YYYY-MM-DD"; instants are milliseconds since the Unix epoch (UTC).
// Local days are not always 24 h long (DST), so a day's bounds are computed, never assumed.

interface LocalParts {
  year: number;
  month: number; // 1-12
  day: number;
  hour: number;
  minute: number;
  second: number;
}

const formatters = new Map<string, Intl.DateTimeFormat>();

function formatter(zone: string): Intl.DateTimeFormat {
  let f = formatters.get(zone);
  if (f === undefined) {
    f = new Intl.DateTimeFormat("en-US", {
      timeZone: zone,
      hourCycle: "h23",
      year: "numeric",
      month: "2-digit",
      day: "2-digit",
      hour: "2-digit",
      minute: "2-digit",
      second: "2-digit",
    });
    formatters.set(zone, f);
  }
  return f;
}

// True when the browser knows `zone`.
export function isKnownZone(zone: string): boolean {
  if (zone === "") return false;
  try {
    formatter(zone);
    return true;
  } catch {
    return false;
  }
}

export function localParts(ms: number, zone: string): LocalParts {
  const parts: Record<string, number> = {};
  for (const p of formatter(zone).formatToParts(new Date(ms))) {
    if (p.type !== "literal") parts[p.type] = Number(p.value);
  }
  return {
    year: parts.year ?? 1970,
    month: parts.month ?? 1,
    day: parts.day ?? 1,
    hour: (parts.hour ?? 0) % 24,
    minute: parts.minute ?? 0,
    second: parts.second ?? 0,
  };
}

// Local wall time minus UTC at instant `ms`, in ms (e.g. -8 h for Los Angeles in winter).
function zoneOffsetMs(ms: number, zone: string): number {
  const p = localParts(ms, zone);
  const asUtc = Date.UTC(p.year, p.month - 1, p.day, p.hour, p.minute, p.second);
  return asUtc - Math.floor(ms / 1000) * 1000;
}

function pad(n: number, width = 2): string {
  return String(n).padStart(width, "0");
}

export function isDay(day: string): boolean {
  const m = /^(\d{4})-(\d{2})-(\d{2})$/.exec(day);
  if (m === null) return false;
  const d = new Date(Date.UTC(Number(m[1]), Number(m[2]) - 1, Number(m[3])));
  return d.getUTCFullYear() === Number(m[1]) && d.getUTCMonth() === Number(m[2]) - 1 && d.getUTCDate() === Number(m[3]);
}

function dayFields(day: string): [number, number, number] {
  if (!isDay(day)) throw new RangeError(`not a date (YYYY-MM-DD): ${day}`);
  return [Number(day.slice(0, 4)), Number(day.slice(5, 7)), Number(day.slice(8, 10))];
}

// The local day of instant `ms` in `zone`.
export function localDay(ms: number, zone: string): string {
  const p = localParts(ms, zone);
  return `${pad(p.year, 4)}-${pad(p.month)}-${pad(p.day)}`;
}

export function addDays(day: string, n: number): string {
  const [y, m, d] = dayFields(day);
  const t = new Date(Date.UTC(y, m - 1, d + n));
  return `${pad(t.getUTCFullYear(), 4)}-${pad(t.getUTCMonth() + 1)}-${pad(t.getUTCDate())}`;
}

// The first instant of local `day` in `zone` (local midnight, or the first instant after a
// skipped midnight).
export function dayStartMs(day: string, zone: string): number {
  const [y, m, d] = dayFields(day);
  const wall = Date.UTC(y, m - 1, d);
  // Two fixed-point steps: the offset at the guess, then at the corrected guess (DST edges).
  let t = wall - zoneOffsetMs(wall, zone);
  t = wall - zoneOffsetMs(t, zone);
  if (localDay(t, zone) !== day) t += 3600 * 1000; // midnight skipped by a DST jump
  return t;
}

// [start, end) of local `day` in `zone`, ms since the epoch.
export function dayRangeMs(day: string, zone: string): [number, number] {
  return [dayStartMs(day, zone), dayStartMs(addDays(day, 1), zone)];
}

// "YYYY-MM-DD HH:MM" in `zone`.
export function formatLocal(ms: number, zone: string): string {
  const p = localParts(ms, zone);
  return `${pad(p.year, 4)}-${pad(p.month)}-${pad(p.day)} ${pad(p.hour)}:${pad(p.minute)}`;
}

// "HH:MM:SS" in `zone`.
export function formatClock(ms: number, zone: string): string {
  const p = localParts(ms, zone);
  return `${pad(p.hour)}:${pad(p.minute)}:${pad(p.second)}`;
}

// "1 h 05 min", "12 min", "40 s".
export function formatDuration(seconds: number): string {
  if (!(seconds > 0)) return "0 min";
  if (seconds < 60) return `${Math.round(seconds)} s`;
  const minutes = Math.round(seconds / 60);
  if (minutes < 60) return `${minutes} min`;
  return `${Math.floor(minutes / 60)} h ${pad(minutes % 60)} min`;
}
