// The dashboard against a coordinator with a read token, as a person meets it: the page asks
// for the token once, shows the sweeps with it, keeps it for the next visit (the
// `waddington_read` cookie) and connects the live stream with it.
// Run by tests/it/dashboard_browser.rs, which starts the coordinator with --read-token:
//
//   node tests/browser/read_token.js <base-url> <sweep-id> <read-token>
//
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

const [base, sweepId, token] = process.argv.slice(2);
const executablePath = process.env.CHROMIUM || "/usr/bin/chromium";

function check(cond, what) {
  if (!cond) throw new Error(what);
  console.log(`CHECK ${what}`);
}

async function main() {
  if (!base || !sweepId || !token) throw new Error("usage: read_token.js <base-url> <sweep-id> <read-token>");
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), "wadd-chromium-"));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath,
    headless: true,
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage"],
  });
  try {
    const page = context.pages()[0] || (await context.newPage());
    page.setDefaultTimeout(30000);
    const prompts = [];
    page.on("dialog", async (d) => {
      prompts.push(d.message());
      if (d.type() === "prompt") await d.accept(token);
      else await d.dismiss();
    });

    // 1. First visit: one prompt, then the sweep list and the live stream.
    await page.goto(`${base}/#/sweeps`);
    const card = page.locator(`.sweep-card[data-sweep-id="${sweepId}"]`);
    await card.waitFor();
    check(prompts.length === 1 && /read token/.test(prompts[0]), `the page asked once for the read token (${prompts.length}: ${prompts[0] || ""})`);
    await page.locator("#live.on").waitFor();
    check(true, "with the token the sweep list shows the sweep and the live stream is connected");
    const cookies = await context.cookies(base);
    const kept = cookies.find((c) => c.name === "waddington_read");
    check(kept && kept.value === token, "the token is kept in the waddington_read cookie");

    // 2. The next visit: no prompt, the same page.
    await page.reload();
    await card.waitFor();
    await page.locator("#live.on").waitFor();
    check(prompts.length === 1, `a later visit does not ask again (${prompts.length} prompts)`);

    // 3. The sweep's own page reads with the same token.
    await page.goto(`${base}/#/sweep/${sweepId}`);
    await page.locator("#figure-waddington").waitFor();
    check(prompts.length === 1, "the sweep page reads with the kept token");
    console.log("PASS");
  } finally {
    await context.close();
  }
}

main().catch((e) => {
  console.log(`FAIL ${e.message.split("\n")[0]}`);
  process.exit(1);
});
