// Writes docs/measurements.md: the 24 measurements on the default female and male bodies (macros
// 0.5, gender 0 / 1) next to the ANSUR II mean and SD for that sex — a sanity check, not a target
// (the population issue calibrates bodies to ANSUR). Usage: node tools/measurement_report.mjs
// [--bench bench.txt] after the native build; the benchmark section is read from Google
// Benchmark's console output when given.
import { execFileSync } from "node:child_process";
import { readFileSync, writeFileSync, mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

const root = new URL("..", import.meta.url).pathname;
const cli = join(root, "build/bin/bodyfit");
const stats = JSON.parse(readFileSync(join(root, "data/ansur2_stats.json"), "utf8"));
const definitions = JSON.parse(readFileSync(join(root, "data/measurements.json"), "utf8"));
const dir = mkdtempSync(join(tmpdir(), "bodyfit-report-"));

function measure(sliders) {
  const obj = join(dir, "body.obj");
  execFileSync(cli, ["body", "--set", sliders, "--out", obj]);
  return JSON.parse(execFileSync(cli, ["measure", obj], { encoding: "utf8" }));
}

const bodies = { female: measure("gender=0"), male: measure("gender=1") };
const fmt = (v, digits = 0) => (v === undefined ? "—" : v.toFixed(digits));
const rows = definitions.measurements.map(({ name, kind }) => {
  const cells = [name, kind];
  for (const sex of ["female", "male"]) {
    const value = bodies[sex][name];
    const ansur = stats.sexes[sex].measurements[name];
    const z = ansur ? (value - ansur.mean) / ansur.sd : undefined;
    const digits = name === "body_mass" ? 1 : 0;
    cells.push(
      fmt(value, digits),
      ansur ? `${fmt(ansur.mean, digits)} ± ${fmt(ansur.sd, digits)}` : "—",
      fmt(z, 1),
    );
  }
  return `| ${cells.join(" | ")} |`;
});

let bench = "";
const benchArg = process.argv.indexOf("--bench");
if (benchArg > 0) {
  const lines = readFileSync(process.argv[benchArg + 1], "utf8").split("\n");
  bench = lines.filter((l) => /^(Run on|BM_.*_median|Benchmark)/.test(l)).join("\n");
}

const text = `# Measurements

The 24 measurements bodyfit knows: what each one is (§1), what the measurement engine reads on
MakeHuman's default bodies (§2, generated), and the choices behind the definitions (§3). How the
engine takes each kind is [method.md](method.md) §3; the data itself is \`data/measurements.json\`.

## 1. The catalogue

Names are stable API: snake_case, values in mm, body mass in kg. Every body measurement is taken on
the template in its A-pose, standing; each is placed against ISO 8559-1:2017 (anthropometric
definitions for clothing) and the ANSUR II column it is calibrated on (the survey and its CSVs:
[data/ansur2/README.md](../data/ansur2/README.md); the column mapping is
\`tools/ansur/ansur_stats.h\`). The allowance is ISO 20685-1's largest acceptable difference between
a scan-derived value and a skilled measurer's (1 kg for mass is the project's choice).

| name | kind | taken | ISO 8559-1 | ANSUR II column | allowance |
|---|---|---|---|---|---|
| stature | height | floor to the top of the head | 5.1.1 | stature | 4 mm |
| cervicale_height | height | floor to the 7th cervical vertebra | 5.1.3 | cervicaleheight | 4 mm |
| waist_height | height | floor to the navel (omphalion) | 5.1 | waistheightomphalion | 4 mm |
| crotch_height | height | floor to the crotch | 5.1.15 | crotchheight | 4 mm |
| knee_height | height | floor to the middle of the kneecap | — | kneeheightmidpatella | 4 mm |
| shoulder_breadth | euclidean | acromion to acromion, straight | 5.4.2 | biacromialbreadth | 4 mm |
| hip_breadth | euclidean | widest breadth of the hips, straight | — | hipbreadth | 4 mm |
| upper_arm_length | euclidean | acromion to radiale (elbow) | 5.4 | acromionradialelength | 5 mm |
| forearm_length | euclidean | radiale to stylion (wrist) | — | radialestylionlength | 5 mm |
| arm_length | geodesic | acromion over the elbow towards the wrist, on the surface | 5.4.14–15 | sleeveoutseam | 5 mm |
| back_waist_length | geodesic | cervicale down the back midline to navel level | 5.4 | waistbacklength | 5 mm |
| crotch_length | geodesic | navel through the crotch to the back at navel level | 5.4.18 | crotchlengthomphalion | 5 mm |
| head_circumference | girth | above the brow ridges, round the fullest part | 5.3.1 | headcircumference | 4 mm |
| neck_circumference | girth | below the larynx, plane normal to the neck | 5.3.2 | neckcircumference | 4 mm |
| shoulder_circumference | girth | horizontal round both deltoids | — | shouldercircumference | 9 mm |
| chest_circumference | girth | horizontal at nipple level, torso only | 5.3.4 | chestcircumference | 9 mm |
| waist_circumference | girth | horizontal at the navel | 5.3.10 | waistcircumference | 9 mm |
| hip_circumference | girth | horizontal at the greatest buttock protrusion | 5.3.13 | buttockcircumference | 9 mm |
| thigh_circumference | girth | below the gluteal fold, normal to the thigh, one leg | 5.3.20 | thighcircumference | 9 mm |
| calf_circumference | girth | largest calf girth, one leg | 5.3.24 | calfcircumference | 4 mm |
| ankle_circumference | girth | smallest girth above the ankle bones | 5.3.25 | anklecircumference | 4 mm |
| upper_arm_circumference | girth | relaxed, midway acromion–radiale, normal to the arm | 5.3.16 | — (ANSUR's biceps girth is flexed) | 4 mm |
| wrist_circumference | girth | at the wrist bone, normal to the forearm | 5.3.19 | wristcircumference | 4 mm |
| body_mass | volume | mesh volume × the model's density | 5.6.1 | weightkg ÷ 10 | 1 kg |

Rules every definition follows:
- A height is measured from the floor, which is the body's lowest vertex (feet on y = 0).
- Landmarks are template vertices or weighted sets of them, each found once by a rule recorded
  beside it (\`bodyfit find-landmarks\`), and shipped inside every model file, so every body, tool
  and browser measures alike.
- Girths are convex-hull perimeters of the loop round the landmark, because a tape bridges hollows.
  Limb girths are cut normal to the limb axis (two landmarks): in the A-pose the limbs are tilted,
  and a horizontal cut would read long.
- ANSUR II measured people standing with their arms down; the template stands in an A-pose. The
  measurements the pose changes (the shoulder girth, the arm lengths) say so in §3.

## 2. Values on the default bodies

Generated by \`node tools/measurement_report.mjs\` from the native build: the catalogue taken by
the measurement engine on MakeHuman's default body with gender 0 (female) and 1 (male), all other
sliders at their defaults, next to the ANSUR II mean ± SD for that sex (data/ansur2_stats.json).
They are not expected to be equal: MakeHuman's default bodies are not average soldiers, and
[population.md](population.md) §3 lists their known biases (arms short, navel high, calves thin).
z = (value − mean) / SD. Lengths in mm, body_mass in kg at 1000 kg/m³ (uncalibrated).

| measurement | kind | female | ANSUR female | z | male | ANSUR male | z |
|---|---|---|---|---|---|---|---|
${rows.join("\n")}

## 3. Definitions and pose notes

- Girths are convex-hull perimeters of the cut loop around the landmark (the tape bridges
  hollows); limb girths are cut normal to the limb axis; the chest drops cut points on arm edges,
  the thigh keeps the left half (x ≥ 0) so touching thighs do not merge, the upper arm keeps arm
  edges only.
- The template is in an A-pose; ANSUR measured standing with arms down. shoulder_circumference is
  taken 60 mm below the acromion around both arms and the torso; arm_length is the shortest
  path across the faces over the elbow, ending where ANSUR's sleeve outseam does, short of
  stylion (docs/models.md).
- waist_circumference is ANSUR's omphalion waist (at the navel), not ISO 8559-1's natural waist.
- crotch_length runs navel → crotch → back waist on the midline, like ANSUR's
  crotchlengthomphalion alone (adding crotchlengthposterioromphalion, its back part, would count
  the back twice: 963 mm). ANSUR's biceps girth is flexed, so upper_arm_circumference has no
  comparable column.

## 4. Benchmark (Google Benchmark, medians of repetitions, 13,380-vertex body)

\`\`\`
${bench || "(run with --bench FILE to include)"}
\`\`\`
`;
writeFileSync(join(root, "docs/measurements.md"), text);
console.log("wrote docs/measurements.md");
