// Hash routes, so that the gateway serves one index.html and every view has a link:
//   #/signin
//   #/                                    the signed-in user's studies
//   #/study/<S>                           patients, open alerts
//   #/study/<S>/patient/<P>[?day=D]       day timeline, week, alerts, sessions
//   #/study/<S>/patient/<P>/session/<ID>  session detail and trajectory
export type Route =
  | { name: "signin" }
  | { name: "home" }
  | { name: "study"; study: string }
  | { name: "patient"; study: string; patient: string; day: string }
  | { name: "session"; study: string; patient: string; session: string }
  | { name: "unknown"; hash: string };

export function parseRoute(hash: string): Route {
  const raw = hash.replace(/^#/, "");
  const [path = "", query = ""] = raw.split("?", 2);
  const parts = path
    .split("/")
    .filter((p) => p !== "")
    .map((p) => {
      try {
        return decodeURIComponent(p);
      } catch {
        return "\u0000";
      }
    });
  const params = new URLSearchParams(query);
  if (parts.includes("\u0000")) return { name: "unknown", hash };
  if (parts.length === 0) return { name: "home" };
  if (parts.length === 1 && parts[0] === "signin") return { name: "signin" };
  if (parts[0] !== "study" || parts[1] === undefined) return { name: "unknown", hash };
  const study = parts[1];
  if (parts.length === 2) return { name: "study", study };
  if (parts[2] === "patient" && parts[3] !== undefined) {
    const patient = parts[3];
    if (parts.length === 4) return { name: "patient", study, patient, day: params.get("day") ?? "" };
    if (parts.length === 6 && parts[4] === "session" && parts[5] !== undefined) {
      return { name: "session", study, patient, session: parts[5] };
    }
  }
  return { name: "unknown", hash };
}

const e = encodeURIComponent;

export const href = {
  signin: (): string => "#/signin",
  home: (): string => "#/",
  study: (study: string): string => `#/study/${e(study)}`,
  patient: (study: string, patient: string, day = ""): string =>
    `#/study/${e(study)}/patient/${e(patient)}${day === "" ? "" : `?day=${e(day)}`}`,
  session: (study: string, patient: string, session: string): string =>
    `#/study/${e(study)}/patient/${e(patient)}/session/${e(session)}`,
};
