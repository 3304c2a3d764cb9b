// Drives headless Chromium over the dashboard as a researcher comparing variants would.
// Run by tests/it/dashboard_browser.rs once both sweeps are trained, with the worker still up:
//
//   node tests/browser/console.js <base-url> <variants-sweep-id> <one-seed-sweep-id> <screenshot-dir> <adaptive-sweep-id>
//
// The variants sweep has two variants × two curricula × two tactile modes × two seeds, too
// short to learn lifting (every lift mean is 0: a tie); the one-seed sweep has one trial per
// curriculum (no interval, no paired test); the adaptive sweep one trial whose first phase ends
// after its first episode. What the page must say is worked out here from
// the coordinator's summary (GET /api/sweeps/{id}/summary), independently of app.js.
// Environment: CHROMIUM (default /usr/bin/chromium), EXPECT_WORKER (the worker's --name),
// EXPECT_PROFILES (experiment::Profile::ALL, comma-separated).
// Prints "CHECK <what>" as checks pass, then "PASS"; "FAIL <why>" and exit 1 otherwise.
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

const [base, variantsId, oneSeedId, shots, adaptiveId] = process.argv.slice(2);
const executablePath = process.env.CHROMIUM || "/usr/bin/chromium";
const workerName = process.env.EXPECT_WORKER || "";
const profiles = (process.env.EXPECT_PROFILES || "").split(",").filter(Boolean);

/** The two ranked metrics and the precision the page shows them at (ties are equal there). */
const METRICS = [{ key: "lift_success_pct", digits: 1, name: "lift success" }, { key: "rotations", digits: 2, name: "rotations" }];
const ALPHA = 0.05;

function check(cond, what) {
  if (!cond) throw new Error(what);
  console.log(`CHECK ${what}`);
}

/** For one cell of the summary (variant × object × tactile × schedule) and one metric: each
 *  curriculum's rank ("1=" when tied at the shown precision) and what the sentence must do. */
function expectedRanking(summary, cell, metric) {
  const rows = summary.groups
    .filter((g) => g.variant === cell.variant && g.object === cell.object && g.tactile === cell.tactile && g.lr_schedule === cell.lr && g.points.length)
    .map((g) => ({ curriculum: g.curriculum, d: g.points[g.points.length - 1][metric.key] }));
  const shown = (r) => Number(r.d.mean.toFixed(metric.digits));
  const rank = new Map(rows.map((r) => {
    const k = 1 + rows.filter((o) => shown(o) > shown(r)).length;
    const tied = rows.filter((o) => shown(o) === shown(r)).length > 1;
    return [r.curriculum, tied ? `${k}=` : String(k)];
  }));
  const top = rows.filter((r) => parseInt(rank.get(r.curriculum), 10) === 1);
  let verdict;
  if (rows.length < 2) verdict = "single";
  else if (top.length > 1) verdict = "tied";
  else {
    const ordered = [...rows].sort((a, b) => shown(b) - shown(a));
    const [a, b] = [ordered[0].curriculum, ordered[1].curriculum];
    const test = summary.paired.find((p) => p.variant === cell.variant && p.object === cell.object && p.tactile === cell.tactile
      && p.lr_schedule === cell.lr && p.metric === metric.key && ((p.a === a && p.b === b) || (p.a === b && p.b === a)));
    const p = test ? (test.p_holm ?? test.p) : null;
    verdict = Number.isFinite(p) && p < ALPHA ? "ordered" : "no-difference";
  }
  return { rows, rank, top: top.map((r) => r.curriculum), verdict };
}

/** The ranking cells the summary has: one per variant × object × tactile × schedule. */
function summaryCells(summary) {
  const cells = new Map();
  for (const g of summary.groups) {
    if (!g.points.length) continue;
    cells.set(`${g.variant}|${g.object}|${g.tactile}|${g.lr_schedule}`, { variant: g.variant, object: g.object, tactile: g.tactile, lr: g.lr_schedule });
  }
  return [...cells.values()];
}

/** Holds the sweep page's ranking to the summary; returns the verdicts seen. */
async function checkRanking(page, summary, labels, what) {
  const verdicts = [];
  for (const cell of summaryCells(summary)) {
    const box = page.locator(`.ranking-cell[data-variant="${cell.variant}"][data-tactile="${cell.tactile}"][data-object="${cell.object}"]`);
    check((await box.count()) === 1, `${what}: a ranking for ${cell.variant || "the sweep"} · ${cell.tactile}`);
    for (const metric of METRICS) {
      const want = expectedRanking(summary, cell, metric);
      const part = box.locator(`.ranking-metric[data-metric="${metric.key}"]`);
      const table = await part.locator("tbody tr").evaluateAll((trs) => trs.map((tr) => ({ curriculum: tr.dataset.curriculum, rank: tr.querySelector("td.rank").textContent })));
      const where = `${what} ${cell.variant || ""} ${cell.tactile} ${metric.name}`;
      check(table.length === want.rows.length && table.every((r) => r.rank === want.rank.get(r.curriculum)),
        `${where}: the table ranks as the means do, ties sharing a rank (${table.map((r) => `${r.rank} ${r.curriculum}`).join(", ")})`);
      const numbers = table.map((r) => parseInt(r.rank, 10));
      check(numbers.every((k, i) => i === 0 || k >= numbers[i - 1]), `${where}: the table is in rank order`);
      const text = await part.locator(".ranking-text").innerText();
      const verdict = await part.locator(".ranking-text").getAttribute("data-verdict");
      check(verdict === want.verdict, `${where}: the sentence's verdict is ${want.verdict} (${verdict}: "${text}")`);
      check(text.startsWith(`By final ${metric.name}`), `${where}: the sentence speaks of ${metric.name} only ("${text.slice(0, 40)}…")`);
      if (want.verdict === "tied") {
        check(/are tied/.test(text) && !/ranks first/.test(text) && want.top.every((c) => text.includes(labels[c])) && table.filter((r) => r.rank === "1=").length === want.top.length,
          `${where}: a tie is said to be a tie, as the table's "1=" ranks ("${text}")`);
      } else if (want.verdict === "no-difference") {
        check(/no difference detected/.test(text) && /(p = [0-9.]+|p < 0\.001|p not computed)/.test(text) && /n = \d+/.test(text) && !/ranks first/.test(text),
          `${where}: a difference the paired test does not support is not put in order ("${text}")`);
      } else if (want.verdict === "ordered") {
        check(text.startsWith(`By final ${metric.name}, ${labels[table[0].curriculum]} ranks first`), `${where}: the sentence names the table's first row first ("${text}")`);
      }
      verdicts.push(want.verdict);
    }
  }
  return verdicts;
}

async function main() {
  if (!base || !variantsId || !oneSeedId || !shots) throw new Error("usage: console.js <base-url> <variants-sweep-id> <one-seed-sweep-id> <screenshot-dir>");
  if (!fs.existsSync(executablePath)) throw new Error(`no Chromium at ${executablePath}: install Debian's chromium package`);
  if (!workerName || profiles.length === 0) throw new Error("EXPECT_WORKER and EXPECT_PROFILES must be set");
  fs.mkdirSync(shots, { recursive: true });
  const profileDir = fs.mkdtempSync(path.join(os.tmpdir(), "wadd-chromium-"));
  const context = await chromium.launchPersistentContext(profileDir, {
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
    const get = async (p) => (await page.request.get(`${base}${p}`)).json();
    const vocab = await get("/api/vocabulary");
    const labels = Object.fromEntries(vocab.curricula.map((c) => [c.id, c.label]));
    const summary = await get(`/api/sweeps/${variantsId}/summary`);
    const { trials } = await get(`/api/sweeps/${variantsId}/trials`);
    const variants = (await get(`/api/sweeps/${variantsId}`)).definition.variants.map((v) => v.name);
    check(variants.length === 2 && trials.length === 16, `the fixture: two variants (${variants}), 16 trials`);

    // 1. The sweep page: a variant column and filters over the trials table.
    await page.goto(`${base}/#/sweep/${variantsId}`);
    await page.locator("#trials-table tbody tr").first().waitFor();
    await page.locator(".ranking-cell").first().waitFor();
    const headers = await page.$$eval("#trials-table thead th", (ths) => ths.map((th) => th.textContent));
    check(headers[1] === "variant", `the trials table has a variant column (${headers.slice(0, 3)})`);
    const cells = await page.$$eval("#trials-table tbody tr td.t-variant", (tds) => tds.map((td) => td.textContent));
    check(JSON.stringify(cells) === JSON.stringify(trials.map((t) => t.variant)), `each row names its trial's variant (${[...new Set(cells)]})`);
    const visibleIds = () => page.$$eval("#trials-table tbody tr", (trs) => trs.filter((tr) => !tr.hidden && tr.offsetParent !== null).map((tr) => Number(tr.dataset.trialId)));
    const [, other] = variants;
    await page.selectOption("#filter-variant", other);
    const onlyOther = trials.filter((t) => t.variant === other).map((t) => t.id);
    check(JSON.stringify(await visibleIds()) === JSON.stringify(onlyOther), `the variant filter shows only ${other}'s ${onlyOther.length} trials`);
    await page.selectOption("#filter-curriculum", "C3");
    const both = trials.filter((t) => t.variant === other && t.curriculum === "C3").map((t) => t.id);
    check(JSON.stringify(await visibleIds()) === JSON.stringify(both), `the curriculum filter narrows it further (${both.length} trials)`);
    check((await page.locator("#trials-shown").innerText()) === `${both.length} of ${trials.length} trials shown`, "the table says how many trials it shows");
    await page.selectOption("#filter-state", "failed");
    check((await visibleIds()).length === 0, "the state filter hides done trials when failed ones are asked for");
    await page.selectOption("#filter-state", "");
    await page.selectOption("#filter-curriculum", "");
    await page.screenshot({ path: path.join(shots, "1-variants-sweep.png"), fullPage: true });

    // 2. The variants compared per curriculum × tactile mode: means, intervals, n and curves.
    const places = [...new Set(summary.groups.map((g) => `${g.curriculum}|${g.tactile}`))];
    const boxes = page.locator("#variant-comparison .variant-compare");
    check((await boxes.count()) === places.length, `the comparison has one panel per curriculum × tactile mode (${await boxes.count()} of ${places.length})`);
    for (const place of places) {
      const [curriculum, tactile] = place.split("|");
      const box = page.locator(`#variant-comparison .variant-compare[data-curriculum="${curriculum}"][data-tactile="${tactile}"]`);
      const rows = await box.locator("tbody tr").evaluateAll((trs) => trs.map((tr) => ({
        variant: tr.dataset.variant,
        values: Object.fromEntries([...tr.querySelectorAll("td[data-metric]")].map((td) => [td.dataset.metric, td.textContent])),
      })));
      check(JSON.stringify(rows.map((r) => r.variant)) === JSON.stringify(variants), `${place}: both variants side by side (${rows.map((r) => r.variant)})`);
      for (const r of rows) {
        const g = summary.groups.find((x) => x.variant === r.variant && x.curriculum === curriculum && x.tactile === tactile);
        const last = g.points[g.points.length - 1];
        for (const m of METRICS) {
          const d = last[m.key];
          const want = `${d.mean.toFixed(m.digits)} ± ${d.ci95.toFixed(m.digits)}`;
          check(r.values[m.key].startsWith(want) && r.values[m.key].endsWith(`n = ${d.count}`), `${place} ${r.variant}: ${m.name} at the last checkpoint, ${want}, n = ${d.count} ("${r.values[m.key]}")`);
        }
      }
      for (const m of METRICS) {
        const series = await box.locator(`.curve[data-metric="${m.key}"] path.curve-line`).evaluateAll((ps) => ps.map((p) => p.getAttribute("data-series")));
        check(JSON.stringify(series) === JSON.stringify(variants), `${place}: the ${m.name} curves of both variants are overlaid (${series})`);
      }
    }
    await page.locator("#variant-comparison").screenshot({ path: path.join(shots, "2-comparison.png") });

    // 3. Each metric's ordering, in words and tables that agree, as far as the tests allow.
    const verdicts = await checkRanking(page, summary, labels, "variants sweep");
    check(verdicts.includes("tied"), `the fixture has a tie (nothing lifts in 4 episodes): ${verdicts}`);
    check(verdicts.includes("no-difference"), `the fixture has a difference the paired test does not support: ${verdicts}`);
    // The two-way ANOVA sentence says which factor explains more only where that is significant.
    for (const r of summary.anova2.filter((x) => x.effect === "curriculum" && (x.metric === "lift_success_pct" || x.metric === "rotations"))) {
      const t = summary.anova2.find((x) => x.effect === "tactile" && x.variant === r.variant && x.object === r.object && x.lr_schedule === r.lr_schedule && x.metric === r.metric);
      const li = page.locator(`#factor-effects li[data-variant="${r.variant}"][data-metric="${r.metric}"]`);
      const text = await li.innerText();
      const larger = r.partial_eta_sq >= t.partial_eta_sq ? r : t;
      if (Number.isFinite(larger.p) && larger.p < ALPHA) {
        check(text.includes(larger === r ? "the curriculum explains more" : "touch explains more"), `ANOVA ${r.variant} ${r.metric}: the significant larger effect explains more ("${text}")`);
      } else {
        check(!/explains more/.test(text) && /detected/.test(text), `ANOVA ${r.variant} ${r.metric}: no factor is said to explain more when its p = ${larger.p.toFixed(3)} ("${text}")`);
      }
    }

    // 3b. One seed per curriculum: no interval, no paired test, so no order either.
    await page.goto(`${base}/#/sweep/${oneSeedId}`);
    await page.locator(".ranking-cell").first().waitFor();
    const single = await get(`/api/sweeps/${oneSeedId}/summary`);
    const singleVerdicts = await checkRanking(page, single, labels, "one-seed sweep");
    const ranking = (await page.$$eval("#ranking .ranking-text, #ranking tbody", (els) => els.map((e) => e.textContent))).join(" ");
    check(!/±/.test(ranking) && /n = 1, no interval/.test(ranking), `with one trial a mean has no "±" interval, and the page says so ("${ranking.replace(/\s+/g, " ").slice(0, 300)}…")`);
    check(singleVerdicts.every((v) => v === "tied" || v === "no-difference"), `one seed orders nothing (${singleVerdicts})`);
    check((await page.locator("#variant-comparison").count()) === 0 && (await page.locator("#trials-table thead th", { hasText: /^variant$/ }).count()) === 0,
      "a sweep without variants has no comparison and no variant column");
    await page.screenshot({ path: path.join(shots, "3-one-seed.png"), fullPage: true });

    // 4. A trial: its variant in the header, any column of its rows as a curve, its downloads.
    const trial = trials.find((t) => t.variant === other);
    await page.goto(`${base}/#/trial/${trial.id}`);
    await page.locator("#curve-metric").waitFor();
    check((await page.locator("h1").innerText()).includes(`variant ${other}`), `the trial page's header says its variant (${await page.locator("h1").innerText()})`);
    const rowsOfTrial = (await get(`/api/trials/${trial.id}/episodes`)).episodes;
    const numeric = Object.keys(rowsOfTrial[0]).filter((k) => k !== "episode" && typeof rowsOfTrial[0][k] === "number");
    const offered = await page.$$eval("#curve-metric option", (os) => os.map((o) => o.value));
    check(JSON.stringify([...offered].sort()) === JSON.stringify([...numeric].sort()) && ["entropy", "approx_kl", "value_loss"].every((k) => offered.includes(k)),
      `the metric selector offers every numeric column of the episode rows (${offered.join(", ")})`);
    const line = () => page.getAttribute("#chosen-curve path.curve-line", "d");
    const before = await line();
    await page.selectOption("#curve-metric", "value_loss");
    await page.locator('#chosen-curve[data-metric="value_loss"]').waitFor();
    const after = await line();
    const wantLast = rowsOfTrial[rowsOfTrial.length - 1].value_loss;
    check(after !== before && (await page.locator("#chosen-curve h3").innerText()) === "value_loss", `choosing value_loss redraws the chart (last value ${wantLast.toFixed(3)})`);
    check((await page.getAttribute("#trial-csv", "href")) === `/api/sweeps/${variantsId}/episodes.csv?trial=${trial.id}`, "the trial links to its rows as CSV");
    const policyHref = await page.getAttribute("#trial-policy", "href");
    const policy = await page.request.get(`${base}${policyHref}`);
    check(policyHref === `/api/trials/${trial.id}/policy.safetensors` && policy.status() === 200, `the trial links to its policy (${policyHref}: ${policy.status()})`);
    await page.screenshot({ path: path.join(shots, "4-trial.png"), fullPage: true });
    check((await page.locator("#trial-switches").count()) === 0, "a fixed curriculum's trial has no switch line of its own");
    const command = (await get(`/api/trials/${trial.id}`)).train_command;
    const shownCommand = await page.locator("#trial-command").innerText();
    check(command.startsWith("waddington train --profile ") && command.includes(` --seed ${trial.seed} `) && shownCommand === command,
      `the trial page shows the command that reruns it locally ("${shownCommand}")`);

    // 4b. A trial of an adaptive curriculum: the switch it made, as the coordinator reports it.
    const [adaptiveTrial] = (await get(`/api/sweeps/${adaptiveId}/trials`)).trials;
    const reported = (await get(`/api/trials/${adaptiveTrial.id}`)).switch_episodes;
    await page.goto(`${base}/#/trial/${adaptiveTrial.id}`);
    await page.locator("#trial-switches").waitFor();
    const shown = await page.locator("#trial-switches").innerText();
    check(JSON.stringify(reported) === "[1]" && shown === "1", `the adaptive trial's page shows its switch (reported ${JSON.stringify(reported)}, shown "${shown}")`);

    // 5. The workers page: the worker that trained the sweeps, connected, re-read every few seconds.
    let reads = 0;
    page.on("request", (r) => { if (r.url() === `${base}/api/workers`) reads += 1; });
    await page.click("a[data-nav=workers]");
    // Named as given, with the process id after a colon (a restarted worker is a new one).
    const row = page.locator(`#workers-table tbody tr[data-worker^="${workerName}:"][data-connected="true"]`).first();
    await row.waitFor();
    check((await row.getAttribute("data-connected")) === "true" && (await row.locator(".w-slots").innerText()) === "2",
      `the workers page lists ${workerName}, connected, with its 2 slots`);
    check(/ago$/.test(await row.locator(".w-contact").innerText()), `it says when the worker was last heard from (${await row.locator(".w-contact").innerText()})`);
    const first = reads;
    await page.waitForTimeout(8000);
    check(reads - first >= 2, `the workers page re-reads /api/workers every few seconds (${reads - first} reads in 8 s)`);
    await page.screenshot({ path: path.join(shots, "5-workers.png"), fullPage: true });

    // 6. The form: the profiles, lift-wide (quick's) by default; the advanced JSON validated live.
    let validations = 0;
    page.on("request", (r) => { if (r.url() === `${base}/api/sweeps/validate`) validations += 1; });
    await page.click("a[data-nav=new]");
    await page.locator("#estimate.valid").waitFor();
    const offeredProfiles = await page.$$eval("#f-profile option", (os) => os.map((o) => o.value));
    check(JSON.stringify([...offeredProfiles].sort()) === JSON.stringify([...profiles].sort()), `the form offers every profile (${offeredProfiles})`);
    check((await page.inputValue("#f-profile")) === "lift-wide", "the profile is lift-wide by default");
    await page.selectOption("#f-preset", "paper");
    await page.waitForFunction(() => document.getElementById("f-profile").value === "paper");
    check(true, "choosing the paper preset shows its own profile, as the coordinator resolves it");
    await page.selectOption("#f-preset", "quick");
    await page.waitForFunction(() => document.getElementById("f-profile").value === "lift-wide");
    const advanced = JSON.stringify({ variants: [{ name: "lr-3e-4", ppo: { learning_rate: 0.0003 } }, { name: "lr-1e-3", ppo: { learning_rate: 0.001 } }] });
    // Typing is checked once it stops, not at every keystroke.
    await page.locator("#estimate.valid").waitFor();
    await page.waitForTimeout(600);
    const sent = validations;
    const typed = "typed-name";
    await page.locator("#f-name").pressSequentially(typed, { delay: 30 });
    await page.waitForTimeout(800);
    check(validations - sent >= 1 && validations - sent <= 2, `the check waits for typing to stop (${validations - sent} validations for ${typed.length} keystrokes)`);
    await page.fill("#f-advanced", advanced);
    const quickTwice = await (await page.request.post(`${base}/api/sweeps/validate`, { data: { preset: "quick", variants: JSON.parse(advanced).variants } })).json();
    await page.locator(`#estimate.valid[data-trials="${quickTwice.trials}"]`).waitFor();
    const estimate = await page.locator("#estimate").innerText();
    check(/2 variants/.test(estimate) && /core-hours/.test(estimate) && /samples/.test(estimate), `the estimate follows the advanced JSON: ${quickTwice.trials} trials ("${estimate.replace(/\s+/g, " ")}")`);
    await page.fill("#f-advanced", "{not json");
    await page.locator('[data-field="advanced"].invalid').waitFor();
    const bad = validations;
    await page.waitForTimeout(800);
    check(/not JSON/.test(await page.locator("#estimate").innerText()) && validations === bad, "JSON that does not parse is marked on the field, and not sent");
    await page.fill("#f-advanced", JSON.stringify({ variants: [{ name: "a" }, { name: "a" }] }));
    await page.locator("#estimate.refused", { hasText: "Not valid" }).waitFor();
    const fieldError = await page.locator('[data-field="advanced"] .field-error').innerText();
    check(/appears twice/.test(fieldError), `the coordinator's field error is shown on the advanced field ("${fieldError}")`);
    await page.fill("#f-advanced", advanced);
    await page.fill("#f-name", "console-form");
    await page.fill("#f-episodes", "2");
    await page.fill("#f-steps_per_episode", "50");
    // lift-wide's 4,000-step rollouts never fill in 2 × 50 steps: refused, saying so.
    await page.locator('[data-field="advanced"].invalid .field-error', { hasText: "rollout_steps" }).waitFor();
    const neverUpdates = await page.locator('[data-field="advanced"] .field-error').innerText();
    check(/variants\[0\]\.ppo\.rollout_steps/.test(neverUpdates) && /never be updated/.test(neverUpdates),
      `a sweep whose policy would never update is refused, naming ppo.rollout_steps ("${neverUpdates}")`);
    const oneUpdatePerEpisode = JSON.parse(advanced);
    for (const v of oneUpdatePerEpisode.variants) v.ppo.rollout_steps = 0;
    await page.fill("#f-advanced", JSON.stringify(oneUpdatePerEpisode));
    await page.locator("#estimate.valid").waitFor();
    await page.screenshot({ path: path.join(shots, "6-form.png"), fullPage: true });
    await page.click("#create-sweep");
    await page.waitForFunction(() => /^#\/sweep\/\d+$/.test(location.hash));
    const newId = (await page.evaluate(() => location.hash)).split("/").pop();
    const def = (await get(`/api/sweeps/${newId}`)).definition;
    check(JSON.stringify(def.variants.map((v) => [v.name, v.ppo.learning_rate, v.profile])) === JSON.stringify([["lr-3e-4", 0.0003, "lift-wide"], ["lr-1e-3", 0.001, "lift-wide"]]) && def.episodes === 2,
      `the advanced JSON reached the created sweep (${def.variants.map((v) => `${v.name} ${v.ppo.learning_rate} ${v.profile}`)}, ${def.episodes} episodes)`);

    // Deleted elsewhere (the CLI, another tab): the list drops its card at once, from the
    // coordinator's `deleted` event, without a reload.
    await page.goto(`${base}/#/sweeps`);
    const created = page.locator(`.sweep-card[data-sweep-id="${newId}"]`);
    await created.waitFor();
    const csrf = { "X-Requested-With": "console-test" };
    await page.request.post(`${base}/api/sweeps/${newId}/cancel`, { headers: csrf });
    const gone = await page.request.delete(`${base}/api/sweeps/${newId}`, { headers: csrf });
    check(gone.status() === 200, `the form's sweep is deleted (${gone.status()})`);
    await created.waitFor({ state: "detached", timeout: 10000 });
    check(await page.locator(`.sweep-card[data-sweep-id="${variantsId}"]`).count() === 1, "a sweep deleted elsewhere leaves the list live; the others stay");

    // The refusals above are the only errors Chromium logs (the 422 answers).
    const unexpected = errors.filter((e) => !/status of 422/.test(e));
    check(unexpected.length === 0, `no other console errors (${unexpected.join(" | ")})`);
  } finally {
    await context.close();
    fs.rmSync(profileDir, { recursive: true, force: true });
  }
}

main().then(
  () => { console.log("PASS"); process.exit(0); },
  (err) => { console.log(`FAIL ${err.message.split("\n")[0]}`); console.error(err.stack); process.exit(1); },
);
