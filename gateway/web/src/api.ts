// The gateway's HTTP JSON query API: POST /v1/QueryService/<Method> with the request message as
// proto3 JSON, `Authorization: Bearer <token>`, errors as {"error": {"code", "message"}} with HTTP
// 400/401/403/404/429/500; GET /v1/whoami for the sign-in.
import type { Int64, PageResponse, WhoAmI } from "./types";

export type QueryMethod =
  | "ListPatients"
  | "GetTimeline"
  | "GetDailySummaries"
  | "ListAlerts"
  | "GetSession"
  | "GetCohort";

// A failed call. `status` is the HTTP status (0 when the gateway could not be reached), `code` the
// canonical code name from the error body (e.g. "PERMISSION_DENIED").
export class ApiError extends Error {
  constructor(
    readonly status: number,
    readonly code: string,
    message: string,
  ) {
    super(message);
    this.name = "ApiError";
  }
}

// Most pages a paginated listing follows before it stops with an error, so that a server that
// keeps returning tokens cannot hang the page.
const kMaxPages = 200;

export class Api {
  constructor(
    private readonly token: string,
    private readonly base = "",
  ) {}

  whoami(): Promise<WhoAmI> {
    return this.request<WhoAmI>("GET", "/v1/whoami");
  }

  call<T>(method: QueryMethod, body: object): Promise<T> {
    return this.request<T>("POST", `/v1/QueryService/${method}`, body);
  }

  // Calls `method` page by page until next_page_token is empty and concatenates the lists that
  // `pick` selects from each response.
  async all<R extends { page?: PageResponse }, E>(
    method: QueryMethod,
    body: object,
    pick: (response: R) => E[] | undefined,
    pageSize = 500,
  ): Promise<E[]> {
    const out: E[] = [];
    let token = "";
    for (let n = 0; n < kMaxPages; ++n) {
      const response = await this.call<R>(method, { ...body, page: { pageSize, pageToken: token } });
      out.push(...(pick(response) ?? []));
      token = response.page?.nextPageToken ?? "";
      if (token === "") return out;
    }
    throw new ApiError(0, "OUT_OF_RANGE", `${method}: more than ${kMaxPages} pages`);
  }

  private async request<T>(verb: "GET" | "POST", path: string, body?: object): Promise<T> {
    let response: Response;
    try {
      response = await fetch(this.base + path, {
        method: verb,
        headers: {
          Authorization: `Bearer ${this.token}`,
          Accept: "application/json",
          ...(body === undefined ? {} : { "Content-Type": "application/json" }),
        },
        body: body === undefined ? undefined : JSON.stringify(body),
      });
    } catch (e) {
      throw new ApiError(0, "UNAVAILABLE", `cannot reach the gateway (${String(e)})`);
    }
    const text = await response.text();
    let parsed: unknown = undefined;
    if (text !== "") {
      try {
        parsed = JSON.parse(text);
      } catch {
        parsed = undefined;
      }
    }
    if (!response.ok) {
      const error = (parsed as { error?: { code?: unknown; message?: unknown } } | undefined)?.error;
      const code = typeof error?.code === "string" ? error.code : `HTTP_${response.status}`;
      const message =
        typeof error?.message === "string" && error.message !== ""
          ? error.message
          : `${verb} ${path}: HTTP ${response.status}`;
      throw new ApiError(response.status, code, message);
    }
    if (parsed === undefined || typeof parsed !== "object" || parsed === null) {
      throw new ApiError(response.status, "DATA_LOSS", `${verb} ${path}: the response is not a JSON object`);
    }
    return parsed as T;
  }
}

// int64 fields arrive as decimal strings (proto3 JSON); microsecond times fit a double exactly
// up to year 2255.
export function toUs(value: Int64 | undefined): number {
  if (value === undefined) return 0;
  const n = typeof value === "number" ? value : Number(value);
  return Number.isFinite(n) ? n : 0;
}
