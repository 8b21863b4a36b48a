// The browser test of `gridmap serve` (issue 30, item 4), run by tests/browser/run.sh against
// a running server: GRIDMAP_URL is its address, GRIDMAP_BIN the binary whose command line
// gives every expected value, SCREENSHOT where the picture goes. It drives Debian's chromium
// (CHROMIUM, default /usr/bin/chromium) through playwright-core, headless and without the
// sandbox (CI runs as root), and exits 1 at the first check that fails.
import { chromium } from "playwright-core";
import { execFileSync } from "node:child_process";
import { mkdtempSync, writeFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

const url = process.env.GRIDMAP_URL;
const bin = process.env.GRIDMAP_BIN;
const screenshot = process.env.SCREENSHOT;
if (!url || !bin) {
  console.error("GRIDMAP_URL and GRIDMAP_BIN must be set (tests/browser/run.sh sets them)");
  process.exit(2);
}
const started = Date.now();

/// The binary's --json report (the expected values).
function cli(args, cwd) {
  return JSON.parse(execFileSync(bin, args, { encoding: "utf8", cwd, stdio: ["ignore", "pipe", "ignore"] }));
}

/// The binary's error line for `args` (it must fail), without "error: ".
function cliError(args, cwd) {
  try {
    execFileSync(bin, args, { encoding: "utf8", cwd, stdio: ["ignore", "pipe", "pipe"] });
  } catch (e) {
    return e.stderr.trim().replace(/^error: /, "");
  }
  throw new Error(`gridmap ${args.join(" ")} succeeded; the test needs a file it refuses`);
}

/// The page's percentage text ("78.19 %") against an expected value: throws unless it reads
/// exactly that value to two decimals.
function assertPercent(text, expected) {
  const want = `${expected.toFixed(2)} %`;
  if (text.trim() !== want) throw new Error(`the page reads '${text.trim()}', expected '${want}'`);
}

function assertEqual(got, want, what) {
  if (got !== want) throw new Error(`${what}: the page shows ${JSON.stringify(got)}, expected ${JSON.stringify(want)}`);
}

/// A negative control: `check` must throw.
function mustThrow(check, what) {
  let threw = false;
  try { check(); } catch (_) { threw = true; }
  if (!threw) throw new Error(`negative control failed: ${what} was accepted`);
  console.log(`ok: negative control: ${what} fails the check`);
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  args: ["--no-sandbox"],
});
const work = mkdtempSync(join(tmpdir(), "gridmap-browser-"));
let failed = false;
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 1000 } });
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  await page.goto(url);
  // Settled: no request in flight and the latest map drawn.
  const settled = () => page.waitForFunction(() => {
    const v = window.gridmap && window.gridmap.view;
    return v && !v.pending && v.busy === 0 && v.mapSeq > 0 && v.mapDone === v.mapSeq;
  }, null, { timeout: 30000 });
  await settled();

  // 1. N = 10: the strict percentage of the paper grid, as `gridmap --modes 10 --json` gives it.
  const t0 = Date.now();
  await page.fill("#n", "10");
  await settled();
  const redraw = Date.now() - t0;
  const trip = await page.evaluate(() => window.gridmap.view.mapMs);
  console.log(`info: N = 10 redrawn ${redraw} ms after the input (the map request's round trip ${trip.toFixed(0)} ms)`);
  const percent = await page.textContent("#percent");
  const expected = cli(["--modes", "10", "--hull", "strict", "--json"]).percent_strict;
  assertPercent(percent, expected);
  assertPercent(percent, 78.19); // the README's value for N = 10 (strict), issue 30's number
  console.log(`ok: N = 10 reads ${percent.trim()} (gridmap --modes 10 --json: ${expected})`);
  mustThrow(() => assertPercent(percent, 78.20), "a wrong expected percentage (78.20)");

  // 2. The hull at (305 um, 120 um) for modes 3,4, clicked on the map, against `gridmap hull`.
  await page.fill("#hull-modes", "3,4");
  const cell = await page.evaluate(() => window.gridmap.umToClient(305, 120));
  await page.mouse.click(cell.x, cell.y);
  await page.waitForFunction(() => document.querySelectorAll("#hull-verdicts .verdict").length === 2
    && window.gridmap.view.busy === 0 && window.gridmap.state.at && window.gridmap.state.at[0] === 305);
  const shown = await page.$$eval("#hull-verdicts .verdict", (els) => els.map((e) => ({
    modes: Number(e.dataset.modes), class: e.dataset.class, authority: Number(e.dataset.authority), text: e.textContent,
  })));
  const hull = cli(["hull", "--at", "305um,120um", "--modes", "3,4", "--json"]);
  assertEqual(shown.length, hull.panels.length, "hull panels");
  hull.panels.forEach((p, i) => {
    assertEqual(shown[i].modes, p.modes, `panel ${i + 1} mode count`);
    assertEqual(shown[i].class, p.class, `verdict for modes 1..${p.modes}`);
    assertEqual(shown[i].authority.toFixed(6), p.authority_um_per_s.toFixed(6), `authority for modes 1..${p.modes}`);
    if (!shown[i].text.includes(p.authority_um_per_s.toFixed(4))) {
      throw new Error(`the verdict text '${shown[i].text}' does not show the authority ${p.authority_um_per_s.toFixed(4)} um/s`);
    }
  });
  console.log(`ok: hull at (305, 120) um: ${shown.map((s) => `N=${s.modes} ${s.class}`).join(", ")}, as gridmap hull --json`);
  const flipped = hull.panels[0].class === "interior" ? "outside" : "interior";
  mustThrow(() => assertEqual(shown[0].class, flipped, "verdict"), `a wrong expected verdict (${flipped})`);

  // 3. Steering: a drag across x1 = H/2 is refused with the reason; one on the same side is reached.
  const dragSteer = async (from, to) => {
    const a = await page.evaluate(([x, y]) => window.gridmap.umToClient(x, y), from);
    const b = await page.evaluate(([x, y]) => window.gridmap.umToClient(x, y), to);
    await page.mouse.move(a.x, a.y);
    await page.mouse.down();
    await page.mouse.move((a.x + b.x) / 2, (a.y + b.y) / 2, { steps: 4 });
    await page.mouse.move(b.x, b.y, { steps: 4 });
    await page.mouse.up();
    await page.waitForFunction(() => window.gridmap.view.steer && window.gridmap.view.busy === 0, null, { timeout: 60000 });
    return { status: await page.textContent("#steer-status"), why: await page.textContent("#steer-why") };
  };
  const across = await dragSteer([200, 100], [600, 150]);
  if (!across.status.startsWith("not reached") || !across.why.includes("invariant")) {
    throw new Error(`a target across x1 = H/2: the page says '${across.status}' / '${across.why}'`);
  }
  console.log(`ok: across x1 = 1/2: ${across.status.split(" (")[0]}; ${across.why.split("\n")[0]}`);
  const same = await dragSteer([200, 100], [300, 150]);
  if (!same.status.startsWith("reached")) throw new Error(`same side: the page says '${same.status}'`);
  const rows = await page.$$eval("#schedule tbody tr", (r) => r.length);
  if (rows < 1) throw new Error("same side: no schedule of modes is shown");
  console.log(`ok: same side: ${same.status}; ${rows} schedule rows`);

  // 4. A field file replaces the ideal modes: the map is `gridmap --field FILE`'s.
  const good = join(work, "chip.csv");
  execFileSync(bin, ["field", "export", "--modes", "12", "--samples", "401", "-o", good], { stdio: "ignore" });
  const seq = await page.evaluate(() => window.gridmap.view.mapSeq);
  await page.setInputFiles("#field-file", good);
  await page.waitForFunction((s) => window.gridmap.view.mapSeq > s, seq, { timeout: 30000 });
  await settled();
  const withField = cli(["--modes", "10", "--field", good, "--json"]);
  assertPercent(await page.textContent("#percent"), withField.percent);
  const source = await page.evaluate(() => window.gridmap.view.summary.field && window.gridmap.view.summary.field.source);
  assertEqual(source, withField.field.source, "the field the map ran on");
  console.log(`ok: field chip.csv: ${await page.textContent("#percent")} as gridmap --modes 10 --field chip.csv --json; field ${source}`);

  // A malformed field file: the page shows the reader's message, as `gridmap field show` gives it.
  const bad = join(work, "bad.csv");
  writeFileSync(bad, "x (um),mode 1 (um/s)\n0,1\nabc,2\n");
  const want = cliError(["field", "show", "bad.csv"], work);
  await page.setInputFiles("#field-file", bad);
  await page.waitForFunction(() => document.querySelector("#field-error").textContent.length > 0, null, { timeout: 30000 });
  const got = (await page.textContent("#field-error")).trim();
  assertEqual(got, want, "the field reader's error");
  console.log(`ok: malformed field file: '${got}'`);

  // 5. A small sweep (p = 3..6, N = 2..12, on the field) through the job endpoints: progress, then R against N.
  await page.fill("#sweep-n", "2-12"); // the field has 12 modes
  await page.click("#sweep-run");
  await page.waitForFunction(() => window.gridmap.view.sweep !== null, null, { timeout: 60000 });
  const records = await page.evaluate(() => window.gridmap.view.sweep.length);
  const sweepStatus = await page.textContent("#sweep-status");
  if (!sweepStatus.startsWith("done") || records !== 4 * 11) {
    throw new Error(`the sweep: '${sweepStatus}', ${records} records (expected 4 p x 11 N)`);
  }
  console.log(`ok: sweep job: ${sweepStatus}, ${records} records drawn`);

  // 6. The state is in the URL: the same address in a new tab shows the same view.
  const again = await browser.newPage({ viewport: { width: 1280, height: 1000 } });
  await again.goto(page.url());
  await again.waitForFunction(() => {
    const v = window.gridmap && window.gridmap.view;
    return v && !v.pending && v.busy === 0 && v.mapDone > 0 && v.mapDone === v.mapSeq && v.hull && v.steer;
  }, null, { timeout: 60000 });
  assertEqual(await again.textContent("#percent"), await page.textContent("#percent"), "the percentage restored from the URL");
  const restored = await again.$$eval("#hull-verdicts .verdict", (els) => els.map((e) => e.dataset.class));
  const before = await page.$$eval("#hull-verdicts .verdict", (els) => els.map((e) => e.dataset.class));
  assertEqual(restored.join(","), before.join(","), "the hull restored from the URL");
  if (!(await again.textContent("#steer-status")).startsWith("reached")) throw new Error("the steered run restored from the URL");
  console.log(`ok: ${page.url().replace(url, "/")} restores N = 10, the field, the hull at (305, 120) um and the steered run`);
  await again.close();

  if (errors.length) throw new Error(`the page threw: ${errors.join("; ")}`);
  if (screenshot) {
    await page.waitForTimeout(1700); // the steering animation
    await page.screenshot({ path: screenshot, fullPage: true });
    console.log(`ok: screenshot ${screenshot}`);
  }
} catch (e) {
  failed = true;
  console.error(`FAILED: ${e.message}`);
} finally {
  await browser.close();
  rmSync(work, { recursive: true, force: true });
}
console.log(`browser test ${failed ? "failed" : "passed"} in ${((Date.now() - started) / 1000).toFixed(1)} s`);
process.exit(failed ? 1 : 0);
