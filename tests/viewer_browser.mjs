// Headless Chromium driven by playwright-core for the viewer tests: a line protocol on stdin so the Python test
// can change the scene between screenshots. Commands: "goto URL", "shot PATH", "key SELECTOR KEY", "quit";
// each answers one JSON line on stdout ({"ok": true, ...} or {"ok": false, "error": ...}).
// Usage: node viewer_browser.mjs PLAYWRIGHT_CORE_DIR USER_DATA_DIR
import { createRequire } from "node:module";
import readline from "node:readline";

const [coreDir, userDataDir] = process.argv.slice(2);
const require = createRequire(import.meta.url);
const { chromium } = require(coreDir);

const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  viewport: { width: 1100, height: 600 },
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
});
const page = context.pages()[0] || (await context.newPage());
const pageErrors = [];
page.on("pageerror", (e) => pageErrors.push(String(e)));

async function run(cmd, arg, rest) {
  if (cmd === "goto") {
    await page.goto(arg, { waitUntil: "load", timeout: 30000 });
    await page.waitForSelector("canvas", { timeout: 30000 });
    await page.waitForTimeout(1500);  // scene messages and first frames
    return { title: await page.title(), canvases: await page.locator("canvas").count(), pageErrors };
  }
  if (cmd === "shot") {
    await page.waitForTimeout(800);
    await page.screenshot({ path: arg });
    return { path: arg };
  }
  if (cmd === "key") {
    const target = page.locator(arg).first();
    await target.focus();
    await target.press(rest);
    return {};
  }
  throw new Error(`unknown command ${cmd}`);
}

const rl = readline.createInterface({ input: process.stdin });
console.log(JSON.stringify({ ok: true, ready: true }));
for await (const line of rl) {
  const [cmd, arg, rest] = line.trim().split(" ");
  if (cmd === "quit") break;
  try {
    console.log(JSON.stringify({ ok: true, ...(await run(cmd, arg, rest)) }));
  } catch (e) {
    console.log(JSON.stringify({ ok: false, error: String(e) }));
  }
}
// A page still rendering in software GL can stall a graceful close: give it 5 s, then exit (playwright kills
// the browser it launched when node exits).
await page.goto("about:blank").catch(() => {});
await Promise.race([context.close(), new Promise((resolve) => setTimeout(resolve, 5000))]);
console.log(JSON.stringify({ ok: true, closed: true }));
process.exit(0);
