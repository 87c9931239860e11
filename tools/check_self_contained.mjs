// Checks that the repository is self-contained (docs/design.md §2): no tracked text file names a
// path outside it, so a fresh clone builds, tests and reads without files from elsewhere. Flags
//   - the research-notes folder and the survey folder that once lived beside the checkout,
//   - absolute paths into the machine's work folder,
//   - a relative path whose leading "../" steps climb above the repository root (resolved from the
//     folder of the file that names it),
//   - the upper-case names of those old notes, which live on as docs/*.md (unless a tracked file
//     of that name exists).
// Binary files (a NUL byte) are skipped: the models embed their definitions, which are checked as
// data/measurements.json. Prints each violation; exits 1 if any.
import { execFileSync } from "node:child_process";
import { readFileSync } from "node:fs";
import { basename, dirname, join } from "node:path";

const root = new URL("..", import.meta.url).pathname;

let tracked;
try {
  tracked = execFileSync("git", ["ls-files", "-z"], { cwd: root, encoding: "utf8" })
    .split("\0")
    .filter(Boolean);
} catch {
  console.log("    self-contained: skipped (not a git checkout)");
  process.exit(0);
}

// Built from pieces so that this file does not name what it forbids.
const up = "\\.\\./";
const outside = [
  { re: new RegExp(`${up}shared\\b`), why: "a folder beside the checkout" },
  { re: /\bshared\/(docs|data)\//, why: "the old shared notes or data folder" },
  { re: new RegExp(`(^|[^\\w.-])\\/${"work"}\\/`), why: "an absolute path into the work folder" },
];
const oldNotes = ["METHOD", "MEASUREMENTS", "MAKEHUMAN", "POPULATION", "STAGE2", "TOOLCHAIN"]
  .concat(["DESIGN", "SIZING", "RIGGING", "MODEL_SIZE"])
  .filter((name) => !tracked.some((f) => basename(f) === `${name}.md`));
const noteRe = new RegExp(`\\b(${oldNotes.join("|")})\\.md\\b`);
// A run of "../" that starts a path (not preceded by a path character).
const climbRe = new RegExp(`(?<![\\w./-])((?:${up})+)`, "g");

// Lines that look like a climb but are not one, each with its reason.
const allowed = [
  { file: "vite.config.js", text: 'outDir: "../dist"', why: "relative to Vite's root, web/" },
];

let violations = 0;
function report(file, i, line, why) {
  if (allowed.some((a) => a.file === file && line.includes(a.text))) return;
  console.error(`${file}:${i + 1}: ${line.trim().slice(0, 160)}  (${why})`);
  violations++;
}

for (const file of tracked) {
  let text;
  try {
    text = readFileSync(join(root, file));
  } catch {
    continue; // deleted in the working tree
  }
  if (text.subarray(0, 8000).includes(0)) continue;
  const depth = dirname(file) === "." ? 0 : dirname(file).split("/").length;
  text
    .toString("utf8")
    .split("\n")
    .forEach((line, i) => {
      for (const { re, why } of outside) if (re.test(line)) report(file, i, line, why);
      if (oldNotes.length && noteRe.test(line))
        report(file, i, line, "a note that is not in the repository: cite docs/*.md");
      for (const m of line.matchAll(climbRe)) {
        if (m[1].length / 3 > depth) report(file, i, line, "a relative path above the root");
      }
    });
}
if (violations) process.exit(1);
console.log(`    self-contained: ok (${tracked.length} tracked files)`);
