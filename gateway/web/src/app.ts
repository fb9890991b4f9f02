// Entry point: sign-in state, the router, and one place that turns API errors into pages
// (401 -> back to sign-in, 403 -> "no access to this study", 404, unreachable gateway, ...).
import { Api, ApiError } from "./api";
import { destroyCharts } from "./charts";
import { h, link } from "./dom";
import { href, parseRoute, type Route } from "./routes";
import type { WhoAmI } from "./types";
import { clearCaches, homeView, patientView, sessionView, signInView, studyView, type Context, type View } from "./views";

const kTokenKey = "ambulo.token";

const main = document.getElementById("main") as HTMLElement;
const who = document.getElementById("who") as HTMLElement;
const signOutButton = document.getElementById("signout") as HTMLButtonElement;
const status = document.getElementById("status") as HTMLElement;

let ctx: Context | null = null;
let renderSeq = 0;
let signInNotice = "";

function storedToken(): string {
  try {
    return sessionStorage.getItem(kTokenKey) ?? "";
  } catch {
    return "";
  }
}

function setSignedIn(token: string, me: WhoAmI | null): void {
  try {
    if (token === "") sessionStorage.removeItem(kTokenKey);
    else sessionStorage.setItem(kTokenKey, token);
  } catch {
    // Storage disabled: the sign-in lasts until the page is reloaded.
  }
  ctx = me === null ? null : { api: new Api(token), me };
  who.textContent = me === null ? "" : `${me.user ?? "?"} (${me.role ?? "?"})`;
  signOutButton.hidden = me === null;
  if (me === null) clearCaches();
}

function signOut(notice: string): void {
  setSignedIn("", null);
  signInNotice = notice;
  if (location.hash !== href.signin()) location.hash = href.signin();
  else void render();
}

async function signIn(token: string): Promise<void> {
  const me = await new Api(token).whoami();
  setSignedIn(token, me);
  location.hash = href.home();
}

function announce(text: string): void {
  status.textContent = text;
}

function errorView(e: unknown, route: Route): View {
  const back = h("p", {}, link(href.home(), "Back to your studies"));
  if (e instanceof ApiError) {
    if (e.status === 403) {
      const study = "study" in route ? route.study : "";
      return {
        title: "No access",
        node: h(
          "div",
          { class: "card error-page", id: "error", "data-code": e.code },
          h("h1", {}, study === "" ? "No access" : `No access to this study (${study})`),
          h("p", {}, "Your account is not allowed to see this study's patients. Ask an administrator for access."),
          h("p", { class: "help" }, e.message),
          back,
        ),
      };
    }
    const heading =
      e.status === 404
        ? "Not found"
        : e.status === 400
          ? "The request was not valid"
          : e.status === 0
            ? "The gateway cannot be reached"
            : e.status === 429
              ? "Too many requests; try again in a moment"
              : "Something went wrong";
    return {
      title: heading,
      node: h(
        "div",
        { class: "card error-page", id: "error", "data-code": e.code },
        h("h1", {}, heading),
        h("p", {}, `${e.code}: ${e.message}`),
        back,
      ),
    };
  }
  return {
    title: "Error",
    node: h(
      "div",
      { class: "card error-page", id: "error", "data-code": "INTERNAL" },
      h("h1", {}, "Something went wrong in the page"),
      h("p", {}, e instanceof Error ? e.message : String(e)),
      back,
    ),
  };
}

function mount(seq: number, view: View): void {
  if (seq !== renderSeq) return; // the user navigated away meanwhile
  destroyCharts();
  main.replaceChildren(view.node);
  document.title = `${view.title} · Ambulo`;
  main.setAttribute("aria-busy", "false");
  view.after?.();
  announce(view.title);
  const heading = main.querySelector("h1");
  if (heading !== null) {
    heading.setAttribute("tabindex", "-1");
    heading.focus({ preventScroll: true });
  }
}

async function render(): Promise<void> {
  const seq = ++renderSeq;
  const route = parseRoute(location.hash);
  main.setAttribute("aria-busy", "true");
  if (route.name === "signin" || ctx === null) {
    if (route.name !== "signin" && storedToken() !== "") {
      // A reload: check the stored token again before showing anything.
      try {
        const token = storedToken();
        setSignedIn(token, await new Api(token).whoami());
      } catch (e) {
        setSignedIn("", null);
        signInNotice = e instanceof ApiError && e.status === 401 ? "Your sign-in has expired. Sign in again." : "";
      }
      if (seq !== renderSeq) return;
    }
    if (ctx === null || route.name === "signin") {
      if (route.name !== "signin") {
        history.replaceState(null, "", href.signin());
      }
      const notice = signInNotice;
      signInNotice = "";
      mount(seq, signInView(notice, signIn));
      return;
    }
  }
  const c = ctx;
  announce("Loading…");
  try {
    let view: View;
    switch (route.name) {
      case "home": {
        const v = homeView(c);
        if (typeof v === "string") {
          history.replaceState(null, "", v);
          void render();
          return;
        }
        view = v;
        break;
      }
      case "study":
        view = await studyView(c, route.study);
        break;
      case "patient":
        view = await patientView(c, route.study, route.patient, route.day);
        break;
      case "session":
        view = await sessionView(c, route.study, route.patient, route.session);
        break;
      default:
        throw new ApiError(404, "NOT_FOUND", `no page at ${location.hash}`);
    }
    mount(seq, view);
  } catch (e) {
    if (seq !== renderSeq) return;
    if (e instanceof ApiError && e.status === 401) {
      signOut("Your sign-in is no longer accepted (the token expired or was disabled). Sign in again.");
      return;
    }
    mount(seq, errorView(e, route));
  }
}

signOutButton.addEventListener("click", () => signOut("You have signed out."));
window.addEventListener("hashchange", () => void render());
void render();
