// Builds the dashboard: type-checks the TypeScript (any error fails the build), bundles it with
// esbuild into one minified ES module, bundles the CSS, and writes index.html with a content hash
// on the asset URLs. Run from a directory that holds node_modules (npm ci), package.json,
// tsconfig.json and src/:
//   node build.mjs --out <web dir>
import { spawnSync } from "node:child_process";
import { createHash } from "node:crypto";
import { mkdirSync, readFileSync, writeFileSync } from "node:fs";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const outIndex = args.indexOf("--out");
if (outIndex < 0 || args[outIndex + 1] === undefined) {
  console.error("usage: node build.mjs --out <web dir>");
  process.exit(2);
}
const out = resolve(args[outIndex + 1]);
const assets = join(out, "assets");
mkdirSync(assets, { recursive: true });

const tsc = spawnSync(process.execPath, [join(here, "node_modules/typescript/bin/tsc"), "-p", join(here, "tsconfig.json")], {
  stdio: "inherit",
});
if (tsc.status !== 0) {
  console.error("dashboard: TypeScript type check failed");
  process.exit(1);
}

const esbuild = await import(join(here, "node_modules/esbuild/lib/main.js"));
const common = { bundle: true, minify: true, logLevel: "warning", legalComments: "linked" };
await esbuild.build({
  ...common,
  entryPoints: [join(here, "src/app.ts")],
  outfile: join(assets, "app.js"),
  format: "esm",
  target: ["es2022"],
  sourcemap: "linked",
  define: { "process.env.NODE_ENV": '"production"' },
});
await esbuild.build({ ...common, entryPoints: [join(here, "src/styles.css")], outfile: join(assets, "app.css") });

const js = readFileSync(join(assets, "app.js"));
const css = readFileSync(join(assets, "app.css"));
const version = createHash("sha256").update(js).update(css).digest("hex").slice(0, 12);
const html = readFileSync(join(here, "src/index.html"), "utf8").replaceAll("%BUILD%", version);
writeFileSync(join(out, "index.html"), html);
console.log(`dashboard: ${out}/index.html, app.js ${(js.length / 1024).toFixed(1)} KiB, app.css ${(css.length / 1024).toFixed(1)} KiB (build ${version})`);
