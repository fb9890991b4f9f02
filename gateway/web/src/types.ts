// The QueryService messages of proto/ambulo/v1/query.proto as they arrive in protobuf's JSON
// mapping: lowerCamelCase names, int64 as decimal strings, and every field that holds its default
// value (0, "", empty list) left out. Every field is therefore optional here; the views read them
// through the helpers in api.ts, which supply the defaults.

export type Int64 = string | number;

export interface TimeRange {
  startUnixUs?: Int64;
  endUnixUs?: Int64;
}

export interface PageRequest {
  pageSize?: number;
  pageToken?: string;
}

export interface PageResponse {
  nextPageToken?: string;
}

export interface ActivityMinutes {
  activity?: string;
  context?: string;
  minutes?: number;
}

export interface DailySummary {
  patientId?: string;
  day?: string;
  timezone?: string;
  minutes?: ActivityMinutes[];
  modelVersion?: string;
  recordedMinutes?: number;
  contextMinutes?: Record<string, number>;
  sessions?: number;
  longestImmobileS?: number;
}

export interface Alert {
  alertId?: string;
  patientId?: string;
  kind?: string;
  state?: string;
  evidence?: TimeRange;
  detail?: string; // the alert's detail object as JSON text
  timezone?: string;
  message?: string; // detail.message
  atUnixUs?: Int64;
  severity?: string; // "info" | "warning" | "critical"
  sessionId?: string;
}

export interface PatientOverview {
  patientId?: string;
  timezone?: string;
  lastUploadUnixUs?: Int64;
  today?: DailySummary;
  openAlerts?: Alert[];
}

export interface ListPatientsResponse {
  patients?: PatientOverview[];
  page?: PageResponse;
}

export interface ActivityBout {
  startUnixUs?: Int64;
  endUnixUs?: Int64;
  activity?: string;
  confidence?: number;
  context?: string;
  sessionId?: string;
  modelVersion?: string;
}

export interface ContextInterval {
  startUnixUs?: Int64;
  endUnixUs?: Int64;
  context?: string;
  confidence?: number;
  sessionId?: string;
  modelVersion?: string;
}

export interface GetTimelineResponse {
  patientId?: string;
  timezone?: string;
  bouts?: ActivityBout[];
  contexts?: ContextInterval[];
  page?: PageResponse;
}

export interface GetDailySummariesResponse {
  summaries?: DailySummary[];
  page?: PageResponse;
}

export interface ListAlertsResponse {
  alerts?: Alert[];
  page?: PageResponse;
}

export interface StreamQuality {
  stream?: string;
  frames?: Int64;
  nominalRateHz?: number;
  effectiveRateHz?: number;
  gaps?: number;
  longestGapS?: number;
}

export interface Calibration {
  sensorId?: string;
  quaternion?: number[];
  angleDeg?: number;
  residualDeg?: number;
  status?: string;
  method?: string;
}

export interface TrajectorySummary {
  sensorId?: string;
  method?: string;
  finalPositionM?: number[];
  distanceM?: number;
  xyzM?: number[];
  stationaryFraction?: number;
  startUnixUs?: Int64;
  endUnixUs?: Int64;
}

export interface SessionDetail {
  sessionId?: string;
  patientId?: string;
  timezone?: string;
  startUnixUs?: Int64;
  endUnixUs?: Int64;
  status?: string;
  jobError?: string;
  quality?: StreamQuality[];
  calibrations?: Calibration[];
  trajectories?: TrajectorySummary[];
  sessionState?: string; // sessions.state: "receiving" | "complete"
  jobState?: string; // latest process_session job: "queued" | "running" | "done" | "failed"
}

// GET /v1/whoami
export interface WhoAmI {
  user?: string;
  role?: string;
  studies?: string[];
}
