// report.html in a real browser: Debian's headless Chromium, driven by
// playwright-core. Asserts no console error, every image loaded with a
// non-zero size, no horizontal overflow at 1280 px, no table header broken
// inside a word, and every link resolving
// to a file; saves a screenshot beside the report.
// usage: node report_test.mjs REPORT_DIR   (exit 77: the browser cannot start, skipped)
import { existsSync } from "node:fs";
import { join, resolve } from "node:path";
import { chromium } from "playwright-core";

const dir = resolve(process.argv[2] ?? ".");
const report = join(dir, "report.html");
const failures = [];
const fail = (what) => failures.push(what);

let browser;
try {
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
           "--disable-component-update", "--disable-sync"],
  });
} catch (e) {
  console.log(`browser test skipped: Chromium cannot start (${String(e.message).split("\n")[0]})`);
  process.exit(77);
}
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  page.on("console", (m) => { if (m.type() === "error") fail(`console error: ${m.text()}`); });
  page.on("pageerror", (e) => fail(`page error: ${e.message}`));
  page.on("requestfailed", (r) => fail(`request failed: ${r.url()}`));
  await page.goto("file://" + report, { waitUntil: "load" });

  const images = await page.$$eval("img", (els) =>
    els.map((i) => ({ src: i.getAttribute("src"), w: i.naturalWidth, h: i.naturalHeight, done: i.complete })));
  if (images.length === 0) fail("no images on the page");
  for (const i of images) if (!i.done || i.w === 0 || i.h === 0) fail(`image not loaded: ${i.src}`);

  const width = await page.evaluate(() => document.documentElement.scrollWidth);
  if (width > 1280) fail(`the page is ${width} px wide at a 1280 px window (horizontal overflow)`);
  const wide = await page.$$eval("table", (ts) =>
    ts.filter((t) => t.getBoundingClientRect().right > document.documentElement.clientWidth + 1).length);
  if (wide > 0) fail(`${wide} table(s) reach past the window`);

  const links = await page.$$eval("a[href]", (as) => as.map((a) => a.getAttribute("href")));
  for (const href of links) {
    if (/^[a-z]+:/i.test(href)) continue;  // external links: none expected, not checked
    if (!existsSync(join(dir, decodeURIComponent(href)))) fail(`broken link: ${href}`);
  }
  // A header that breaks inside a word ("compon|ent") is narrower than that word.
  const broken = await page.$$eval("th", (ths) => {
    const ctx = document.createElement("canvas").getContext("2d");
    return ths.filter((t) => {
      const s = getComputedStyle(t);
      ctx.font = `${s.fontWeight} ${s.fontSize} ${s.fontFamily}`;
      const inner = t.clientWidth - parseFloat(s.paddingLeft) - parseFloat(s.paddingRight);
      return t.textContent.split(/\s+/).some((w) => ctx.measureText(w).width > inner + 1);
    }).map((t) => t.textContent);
  });
  if (broken.length > 0) fail(`${broken.length} table header(s) break inside a word: ${broken.slice(0, 3).join(" | ")}`);
  const headers = await page.$$eval("th", (ths) => ths.map((t) => getComputedStyle(t).textAlign));
  if (headers.some((a) => a === "right")) fail("table header cells are right-aligned");

  await page.screenshot({ path: join(dir, "screenshot.png"), fullPage: true });
  console.log(`${images.length} images, ${links.length} links, page width ${width} px; screenshot ${join(dir, "screenshot.png")}`);
} finally {
  await browser.close();
}
for (const f of failures) console.log(`FAIL: ${f}`);
console.log(`browser: ${failures.length === 0 ? 1 : 0} passed, ${failures.length === 0 ? 0 : 1} failed`);
process.exit(failures.length === 0 ? 0 : 1);
