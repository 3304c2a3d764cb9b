// Drives headless Chromium over the Waddington dashboard, as a person would look at it.
// Run by tests/dashboard_browser.rs, which starts the coordinator and a worker:
//
//   node tests/browser/dashboard.js <base-url> <sweep-id> <screenshot-dir>
//
// Environment: CHROMIUM (default /usr/bin/chromium), EXPECT_CURRICULA (e.g. "C1,C3"),
// EXPECT_TACTILE (e.g. "none,3d"), DONE_TIMEOUT_S (default 600), QUICK_PRESET_JSON (the quick
// preset as experiment::sweep::SweepRequest::quick() serialises), EXPECT_VOCABULARY (what the
// page must show, computed in Rust from figures::palette and experiment's presets:
// {colours: {id: "#rrggbb"}, labels: {id: label}, tactile_labels: {mode: label},
// band_colour, presets: [{id, name, curricula, tactile, objects, seeds, episodes,
// steps_per_episode, lr_schedule, checkpoint_every}]}), EXPECT_CLAIM ("id=verdict": a registered
// hypothesis the claims panel must show with that verdict).
// Protocol with the caller: prints "READY" once the sweep list is shown (the caller then
// starts the worker), and lines "CHECK <what>" as checks pass; exits 1 with "FAIL <why>".
"use strict";

const fs = require("fs");
const path = require("path");
const os = require("os");

let chromium;
try {
  ({ chromium } = require("playwright-core"));
} catch (e) {
  console.log("FAIL playwright-core is not installed: run `npm ci --prefix tests/browser` (or npm install there)");
  process.exit(2);
}

const [base, sweepId, shots] = process.argv.slice(2);
const executablePath = process.env.CHROMIUM || "/usr/bin/chromium";
const curricula = (process.env.EXPECT_CURRICULA || "").split(",").filter(Boolean);
const tactile = (process.env.EXPECT_TACTILE || "").split(",").filter(Boolean);
const doneTimeout = 1000 * Number(process.env.DONE_TIMEOUT_S || 600);
const expected = JSON.parse(process.env.EXPECT_VOCABULARY || "null");

/** "#1f77b4" → "rgb(31, 119, 180)", as getComputedStyle spells a colour. */
function rgb(hex) {
  const [r, g, b] = [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16));
  return `rgb(${r}, ${g}, ${b})`;
}

function check(cond, what) {
  if (!cond) throw new Error(what);
  console.log(`CHECK ${what}`);
}

async function main() {
  if (!base || !sweepId || !shots) throw new Error("usage: dashboard.js <base-url> <sweep-id> <screenshot-dir>");
  if (!expected) throw new Error("EXPECT_VOCABULARY is not set");
  if (!fs.existsSync(executablePath)) throw new Error(`no Chromium at ${executablePath}: install Debian's chromium package`);
  fs.mkdirSync(shots, { recursive: true });
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), "wadd-chromium-"));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath,
    headless: true,
    viewport: { width: 1400, height: 1000 },
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage"],
  });
  const errors = [];
  try {
    const page = context.pages()[0] || (await context.newPage());
    page.setDefaultTimeout(30000);
    page.on("console", (msg) => { if (msg.type() === "error") errors.push(`console: ${msg.text()} (${msg.location().url || ""})`); });
    page.on("pageerror", (err) => errors.push(`page error: ${err.message}`));
    page.on("requestfailed", (req) => {
      // An EventSource torn down by a navigation is not a failure of the page.
      if (!req.url().endsWith("/api/events")) errors.push(`request failed: ${req.url()} ${req.failure() && req.failure().errorText}`);
    });

    // 1. The sweep list, before any worker runs: the sweep is there, queued, with its totals.
    await page.goto(`${base}/#/sweeps`);
    const card = page.locator(`.sweep-card[data-sweep-id="${sweepId}"]`);
    await card.waitFor();
    await page.locator("#live.on").waitFor();
    check(true, "the sweep list shows the sweep and the live stream is connected");
    const before = await card.locator(".episodes-done").innerText();
    check(/episodes\s+0 \//.test(before), `the sweep starts with no episodes done (${before.trim()})`);
    await page.screenshot({ path: path.join(shots, "1-sweeps-queued.png"), fullPage: true });
    console.log("READY");

    // 2. The worker runs: the list follows over server-sent events, without a reload.
    await page.evaluate(() => { window.__notReloaded = true; });
    await card.locator(".bar.trials span.running, .bar.trials span.done").first().waitFor({ timeout: doneTimeout });
    await page.screenshot({ path: path.join(shots, "2-sweeps-running.png"), fullPage: true });
    await page.locator(`.sweep-card[data-sweep-id="${sweepId}"] .badge.done`).waitFor({ timeout: doneTimeout });
    check(await page.evaluate(() => window.__notReloaded === true), "progress arrived live, without reloading the page");
    const done = page.locator(`.sweep-card[data-sweep-id="${sweepId}"]`);
    const counts = await done.locator(".trial-counts").innerText();
    const total = Number((counts.match(/of (\d+) trials/) || [])[1]);
    check(total > 0 && new RegExp(`${total} done`).test(counts), `the sweep list shows every trial done (${counts.replace(/\s+/g, " ")})`);
    const width = await done.locator(".bar.trials span.done").evaluate((el) => el.style.width);
    check(width === "100%", `the trials progress bar is full (${width})`);
    const eps = await done.locator(".episodes-done").innerText();
    check(/100\.0 %/.test(eps), `the episodes count is complete (${eps.trim()})`);
    await page.screenshot({ path: path.join(shots, "3-sweeps-done.png"), fullPage: true });

    // 3. The sweep page: the Waddington figure with one path per curriculum in each panel.
    await page.click(`.sweep-card[data-sweep-id="${sweepId}"] a.name`);
    await page.locator("#figure-waddington svg.wadd-figure").waitFor();
    const panels = await page.$$eval("#figure-waddington g.waddington-panel", (gs) => gs.map((g) => ({
      tactile: g.getAttribute("data-tactile"),
      paths: [...g.querySelectorAll("g.curriculum-path")].map((p) => p.getAttribute("data-curriculum")),
      points: [...g.querySelectorAll("g.curriculum-path")].map((p) => (p.getAttribute("data-episodes") || "").split(",").filter(Boolean).length),
    })));
    if (tactile.length) {
      check(JSON.stringify(panels.map((p) => p.tactile)) === JSON.stringify(tactile), `one Waddington panel per tactile mode (${panels.map((p) => p.tactile)})`);
    }
    for (const p of panels) {
      const want = curricula.length ? curricula : [...new Set(p.paths)];
      check(JSON.stringify(p.paths) === JSON.stringify(want), `panel ${p.tactile}: one path per curriculum (${p.paths})`);
      check(p.points.every((n) => n >= 2), `panel ${p.tactile}: every path goes through at least two checkpoints (${p.points})`);
    }
    const visible = await page.locator("#figure-waddington svg.wadd-figure").boundingBox();
    check(visible && visible.width > 400 && visible.height > 200, `the Waddington figure is drawn large enough to read (${visible && Math.round(visible.width)}×${visible && Math.round(visible.height)})`);
    for (const name of ["joint", "reward-boxplots", "violins", "hold", "reliable"]) {
      await page.locator(`#figure-${name} svg.wadd-figure`).waitFor();
    }
    check(true, "the joint, reward boxplot, violin, hold and reliable figures are shown");
    // The worker measures the grasp: every trial is a dot of the hold figure, in its tactile panel.
    const dots = await page.$$eval("#figure-hold g.hold-panel", (gs) => gs.map((g) => ({
      tactile: g.getAttribute("data-tactile"),
      dots: [...g.querySelectorAll("g.trial-dot")].map((d) => ({ tactile: d.getAttribute("data-tactile"), grasp: Number(d.getAttribute("data-grasp-pct")) })),
    })));
    const dotCount = dots.reduce((n, p) => n + p.dots.length, 0);
    check(dotCount === total && dots.every((p) => p.dots.every((d) => d.tactile === p.tactile && d.grasp >= 0 && d.grasp <= 100)),
      `the hold figure has one dot per trial (${dotCount} of ${total}) in its tactile panel, at a grasp in 0–100 %`);
    const complete = await page.getAttribute("#figure-waddington svg.wadd-figure", "data-complete");
    check(complete === "true", "a finished sweep's figures are not marked as data so far");
    for (const metric of ["lift_success_pct", "rotations"]) {
      const ranked = await page.$$eval(`.ranking-table[data-metric="${metric}"] tbody tr`, (rows) => rows.map((r) => r.getAttribute("data-curriculum")));
      check(ranked.length > 0 && (!curricula.length || ranked.length === panels.length * curricula.length), `the ${metric} ranking lists each curriculum per tactile mode (${ranked})`);
    }
    const words = (await page.locator(".ranking-cell").first().locator(".ranking-text").allInnerTexts()).join(" ");
    check(/ranks first|are tied|no difference detected/.test(words) && /lift success/.test(words) && /rotations/.test(words), `the ranking says it in words: "${words.slice(0, 160)}…"`);
    // The paper's title as a sentence: with two curricula × two tactile modes × two seeds done,
    // the summary's two-way ANOVA says which factor explains more where that effect is
    // significant, and that no difference is detected otherwise (tests/browser/console.js
    // holds each sentence to its p).
    const summaryNow = await (await page.request.get(`${base}/api/sweeps/${sweepId}/summary`)).json();
    if ((summaryNow.anova2 || []).length > 0) {
      const factors = await page.locator("#factor-effects").innerText();
      check(/explains more|detected/.test(factors) && /partial η²/.test(factors), `the two-way ANOVA is stated in words: "${factors.replace(/\s+/g, " ").slice(0, 140)}…"`);
    } else {
      check((await page.locator("#factor-effects").count()) === 0, "without a two-way ANOVA there is no curriculum-or-touch sentence");
    }
    const rows = await page.locator("#trials-table tbody tr").count();
    check(rows === total, `the trials table has every trial (${rows})`);
    // A sweep with registered hypotheses shows what the coordinator decided of them.
    if (process.env.EXPECT_CLAIM) {
      const [claimId, verdict] = process.env.EXPECT_CLAIM.split("=");
      const row = page.locator(`#claims tr[data-id="${claimId}"]`);
      await row.waitFor({ timeout: 30000 });
      check((await row.getAttribute("data-verdict")) === verdict, `the claims panel shows ${claimId} as ${verdict} (${(await row.innerText()).replace(/\s+/g, " ")})`);
      const note = await page.locator("#claims p").first().innerText();
      check(/Registered .* SHA-256 [0-9a-f]{12}/.test(note), `the claims panel shows the registration (${note.slice(0, 120)})`);
    }

    // 3b. The page draws in the figures' colours and names (served by GET /api/vocabulary).
    const swatches = async (selector) => page.$$eval(selector, (trs) => trs.map((tr) => {
      const cell = tr.querySelector(".swatch").parentElement;
      return { colour: getComputedStyle(tr.querySelector(".swatch")).backgroundColor, label: cell.textContent.trim() };
    }));
    const rankingRows = await page.$$eval(".ranking-table tbody tr", (trs) => trs.map((tr) => tr.getAttribute("data-curriculum")));
    const rankingSwatches = await swatches(".ranking-table tbody tr");
    check(rankingSwatches.every((s, i) => s.colour === rgb(expected.colours[rankingRows[i]]) && s.label === expected.labels[rankingRows[i]]),
      `the ranking shows each curriculum in the figures' colour and name (${rankingSwatches.map((s) => `${s.label} ${s.colour}`)})`);
    const trialCurricula = (await (await page.request.get(`${base}/api/sweeps/${sweepId}/trials`)).json()).trials.map((t) => t.curriculum);
    const trialSwatches = await swatches("#trials-table tbody tr");
    check(trialSwatches.length === trialCurricula.length
      && trialSwatches.every((s, i) => s.colour === rgb(expected.colours[trialCurricula[i]]) && s.label === expected.labels[trialCurricula[i]]),
      "the trials table shows each trial's curriculum in the figures' colour and name");
    const tactileCells = await page.$$eval("#trials-table tbody tr td:nth-child(3)", (tds) => tds.map((td) => td.textContent));
    check(tactileCells.every((t) => Object.values(expected.tactile_labels).includes(t)), `the trials table names tactile modes as the figures do (${[...new Set(tactileCells)]})`);
    const hashed = await page.evaluate((ids) => Object.fromEntries(ids.map((id) => [id, curriculumColour(id)])), Object.keys(expected.colours));
    check(Object.entries(expected.colours).every(([id, hex]) => hashed[id] === hex),
      `the page colours every curriculum, a user's own too, as figures::curriculum_colour_hex does (${JSON.stringify(hashed)})`);
    await page.screenshot({ path: path.join(shots, "4-sweep.png"), fullPage: true });
    await page.locator("#figure-waddington").screenshot({ path: path.join(shots, "5-waddington.png") });

    // 4. One trial: its four learning curves, the curriculum switch marked.
    await page.click("#trials-table tbody tr:first-child a");
    await page.locator("#trial-curves .curve svg path.curve-line").first().waitFor();
    const curves = await page.locator("#trial-curves .curve svg path.curve-line").count();
    check(curves === 4, `the trial page draws four learning curves (${curves})`);
    const strokes = await page.$$eval("#trial-curves .curve svg path.curve-line", (ps) => ps.map((p) => p.getAttribute("stroke")));
    check(strokes.every((c) => c === expected.colours[trialCurricula[0]]), `the curves are drawn in the trial's curriculum colour (${trialCurricula[0]}: ${strokes[0]})`);
    const band = await page.getAttribute("#trial-curves .curve svg rect.band", "fill");
    check(band === expected.band_colour, `the desired lift band is the figures' colour (${band})`);
    check((await page.locator("#trial-curves .curve svg line.switch").count()) === 4, "each learning curve marks the curriculum switch");
    await page.screenshot({ path: path.join(shots, "6-trial.png"), fullPage: true });

    // 4b. The trial's replays: #replay animates a checkpoint's evaluation episode.
    await page.locator("#replay svg .replay-ball").waitFor();
    const replayOptions = await page.$$eval("#replay-episode option", (os) => os.map((o) => Number(o.value)));
    check(replayOptions.length >= 2, `the replay selector lists the checkpoints (${replayOptions})`);
    const scene = await page.$$eval("#replay svg *", (els) => els.map((e) => e.getAttribute("class")).filter(Boolean));
    const count = (c) => scene.filter((x) => x === c).length;
    check(count("replay-floor") === 1 && count("replay-band") === 1 && count("replay-palm") === 1 && count("replay-link") === 6 &&
      count("replay-pad") === 3 && count("replay-ball") === 1 && count("replay-mark") === 1 && count("replay-force") === 3,
      "the replay draws the floor, the lift band, the palm, both links and the pad of each finger, the ball with its mark and three force arrows");
    const frameNow = async () => Number(await page.locator("#replay").getAttribute("data-frame"));
    const f0 = await frameNow();
    await page.waitForFunction((f) => Number(document.getElementById("replay").dataset.frame) !== f, f0, { timeout: 5000 });
    check(true, `frames advance while the replay plays (from frame ${f0} to ${await frameNow()})`);
    await page.click("#replay-play");
    check((await page.locator("#replay").getAttribute("data-playing")) === "false", "the play button pauses");
    const paused = await frameNow();
    await page.waitForTimeout(400);
    check((await frameNow()) === paused, `a paused replay stays on its frame (${paused})`);
    const max = Number(await page.locator("#replay-scrubber").getAttribute("max"));
    const picture = () => page.locator("#replay svg").innerHTML();
    await page.locator("#replay-scrubber").fill("0");
    const first = await picture();
    await page.locator("#replay-scrubber").fill(String(max));
    check((await frameNow()) === max && (await page.locator("#replay-scrubber").inputValue()) === String(max), `the scrubber moves the replay to its last frame (${max})`);
    check((await picture()) !== first, "the scene at the last frame differs from the first");
    await page.selectOption("#replay-speed", "2");
    await page.selectOption("#replay-episode", String(replayOptions[0]));
    await page.locator(".replay-stats", { hasText: `after ${replayOptions[0]} training episodes` }).waitFor({ timeout: 5000 });
    check(true, `choosing checkpoint ${replayOptions[0]} loads its replay`);
    await page.click("#replay-play");
    const f1 = await frameNow();
    await page.waitForFunction((f) => Number(document.getElementById("replay").dataset.frame) !== f, f1, { timeout: 5000 });
    check(true, "play resumes the animation at 2× speed");
    await page.locator("#replay").screenshot({ path: path.join(shots, "6b-replay.png") });

    check(errors.length === 0, `no console errors while browsing (${errors.join(" | ")})`);

    // 5. A slow answer for a page the user has left does not draw over the newer page: the
    // sweep's status is held back until the user has moved on to the form.
    let release, intercepted;
    const held = new Promise((r) => { release = r; });
    const seen = new Promise((r) => { intercepted = r; });
    await page.route(`**/api/sweeps/${sweepId}`, async (r) => { intercepted(); await held; await r.continue(); });
    await page.evaluate((id) => { location.hash = `#/sweep/${id}`; }, sweepId);
    await seen;
    await page.click("a[data-nav=new]");
    await page.locator("#new-sweep").waitFor();
    const late = page.waitForResponse((r) => r.url() === `${base}/api/sweeps/${sweepId}`);
    release();
    await late;
    await page.waitForTimeout(500);
    check((await page.locator("#new-sweep").count()) === 1 && (await page.locator("#sweep-status").count()) === 0,
      "a sweep page answered after the user moved on does not replace the form");
    await page.unroute(`**/api/sweeps/${sweepId}`);

    // 5b. The form offers the coordinator's presets and fills in each one's values.
    const offered = await page.$$eval("#f-preset option", (os) => os.map((o) => o.value).filter(Boolean));
    check(JSON.stringify([...offered].sort()) === JSON.stringify(expected.presets.map((p) => p.id).sort()), `the form offers every preset (${offered})`);
    for (const want of expected.presets) {
      await page.selectOption("#f-preset", want.id);
      const shown = await page.evaluate(() => {
        const form = document.getElementById("new-sweep");
        const checked = (key) => [...form.querySelectorAll(`input[name=${key}]:checked`)].map((b) => b.value);
        const number = (key) => Number(form.elements[key].value);
        return { name: form.elements.name.value, curricula: checked("curricula"), tactile: checked("tactile"), objects: checked("objects"),
          seeds: number("seeds"), episodes: number("episodes"), steps_per_episode: number("steps_per_episode"),
          lr_schedule: checked("lr_schedule"), checkpoint_every: number("checkpoint_every") };
      });
      const mismatched = Object.keys(shown).filter((k) => JSON.stringify(shown[k]) !== JSON.stringify(want[k]));
      check(mismatched.length === 0, `preset ${want.id}: the form shows the coordinator's values (${mismatched.map((k) => `${k} ${JSON.stringify(shown[k])} ≠ ${JSON.stringify(want[k])}`).join("; ") || "all fields"})`);
    }

    // 5c. The new-sweep form refuses an invalid sweep, visibly, and stays on the form.
    for (const box of await page.locator("input[name=curricula]").all()) await box.uncheck();
    await page.fill("#f-episodes", "0");
    await page.fill("#f-name", "should be refused");
    await page.click("#create-sweep");
    await page.locator("#form-error").waitFor({ state: "visible" });
    const summary = await page.locator("#form-error").innerText();
    check(/refused/i.test(summary), `the form shows the refusal: "${summary.replace(/\s+/g, " ").slice(0, 160)}"`);
    const fieldErrors = await page.$$eval("[data-field].invalid", (els) => els.map((e) => e.getAttribute("data-field")));
    check(fieldErrors.includes("episodes") && fieldErrors.includes("curricula"), `the bad fields are marked inline (${fieldErrors})`);
    const inline = await page.locator('[data-field="episodes"] .field-error').innerText();
    check(inline.trim().length > 0 && (await page.locator('[data-field="episodes"] .field-error').isVisible()), `the episodes field says why: "${inline.trim()}"`);
    check((await page.evaluate(() => location.hash)) === "#/new", "the refused form stays on the page");
    await page.screenshot({ path: path.join(shots, "7-form-refused.png"), fullPage: true });
    const list = await (await page.request.get(`${base}/api/sweeps`)).json();
    check(!list.sweeps.some((s) => s.name === "should be refused"), "the refused sweep was not created");

    // 6. A valid sweep from the form: the quick preset with two fields changed. The preset
    // decides what was not changed (its profile too), and the page moves to the new sweep.
    await page.selectOption("#f-preset", "quick");
    await page.fill("#f-name", "from-the-form");
    await page.fill("#f-episodes", "2");
    await page.fill("#f-steps_per_episode", "50");
    // quick's lift-wide updates every 4,000 steps, more than 2 × 50: one update per episode instead.
    await page.fill("#f-advanced", JSON.stringify({ ppo: { rollout_steps: 0 } }));
    for (const box of await page.locator("input[name=curricula]").all()) {
      // C1 and C3: not the quick preset's own choice (C1, C2), so the change must travel.
      if (["C1", "C3"].includes(await box.getAttribute("value"))) await box.check(); else await box.uncheck();
    }
    await page.click("#create-sweep");
    await page.waitForFunction(() => /^#\/sweep\/\d+$/.test(location.hash));
    await page.locator("#sweep-status h1", { hasText: "from-the-form" }).waitFor();
    const newId = (await page.evaluate(() => location.hash)).split("/").pop();
    const def = (await (await page.request.get(`${base}/api/sweeps/${newId}`)).json()).definition;
    check(def.episodes === 2 && def.steps_per_episode === 50 && def.curricula.map((c) => c.id).join() === "C1,C3",
      `the form's changed fields reached the coordinator (episodes ${def.episodes}, steps ${def.steps_per_episode}, ${def.curricula.map((c) => c.id)})`);
    const quick = JSON.parse(process.env.QUICK_PRESET_JSON || "null");
    if (!quick) throw new Error("QUICK_PRESET_JSON is not set");
    const seeds = typeof quick.seeds === "number" ? quick.seeds : quick.seeds.length;
    const profile = quick.profile || "paper";
    const variant = def.variants[0];
    check(def.seeds.length === seeds && def.tactile.join() === quick.tactile.join() && variant.profile === profile,
      `the quick preset decided the rest (seeds ${def.seeds}, tactile ${def.tactile}, profile ${variant.profile}, learning rate ${variant.ppo.learning_rate})`);
    await page.screenshot({ path: path.join(shots, "8-form-created.png"), fullPage: true });

    // The refusal itself is the one error Chromium logs (the 422 answer).
    const unexpected = errors.filter((e) => !/status of 422/.test(e));
    check(unexpected.length === 0, `no other console errors (${unexpected.join(" | ")})`);
  } finally {
    await context.close();
    fs.rmSync(profile, { recursive: true, force: true });
  }
}

main().then(
  () => { console.log("PASS"); process.exit(0); },
  (err) => { console.log(`FAIL ${err.message.split("\n")[0]}`); console.error(err.stack); process.exit(1); },
);
