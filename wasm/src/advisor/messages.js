// The advisor's words, English and German. A catalogue is chosen by the `locale` attribute's
// language (de-AT → de); anything else is English. Numbers are formatted by the caller (units.js,
// Intl) and passed in as text, so a message never formats a number itself.

const en = {
  facade: "Find my size",
  facadeDone: (size) => `Your size: ${size}`,
  title: "Find your size",
  privacy: "Your measurements stay on this device. Nothing you type is sent anywhere.",
  close: "Close",
  loading: "Loading the size advisor…",
  chartFor: (name) => `Size chart: ${name}`,
  sex: "Body",
  female: "Female",
  male: "Male",
  height: "Height",
  weight: "Weight",
  fit: "Fit you like",
  fitTight: "Close fitting",
  fitRegular: "Regular",
  fitLoose: "Relaxed",
  unitsHeight: "Height unit",
  unitsWeight: "Weight unit",
  cm: "cm",
  ftin: "ft + in",
  kg: "kg",
  lb: "lb",
  stlb: "st + lb",
  ft: "ft",
  in: "in",
  st: "st",
  submit: "Show my size",
  next: "Use this measurement",
  skip: "Skip",
  question: (n, of) => `Question ${n} of ${of}`,
  optional: "Optional: one tape measurement makes the answer surer.",
  howTo: "How to measure",
  picture: (what) => `Where the tape goes for ${what}`,
  names: {
    chest_circumference: "Chest",
    waist_circumference: "Waist",
    hip_circumference: "Hips",
    neck_circumference: "Neck",
    thigh_circumference: "Thigh",
    crotch_height: "Inside leg",
    arm_length: "Arm length",
    stature: "Height",
    body_mass: "Weight",
  },
  how: {
    chest_circumference:
      "Stand relaxed, arms down. Put the tape round the fullest part of your chest, level all the way round, snug but not tight.",
    waist_circumference:
      "Put the tape round your middle at the height of your navel, level, and breathe out normally before reading it.",
    hip_circumference:
      "Feet together. Put the tape round the fullest part of your bottom, level all the way round.",
    neck_circumference:
      "Put the tape round your neck just below the Adam's apple, sloping slightly down at the front.",
    thigh_circumference: "Put the tape round the top of one thigh, just below the crotch.",
    crotch_height:
      "Stand against a wall, shoes off. Measure from the crotch straight down to the floor.",
    arm_length:
      "Arm slightly bent. Measure from the shoulder's outer point over the elbow to the wrist bone.",
  },
  result: "Your size",
  sure: (words, pct) => `${words} (${pct})`,
  sureHigh: "Very likely",
  sureMedium: "Likely",
  sureLow: "Unsure",
  alternative: (size, pct) => `Next best: ${size} (${pct})`,
  between: (a, b) => `Between ${a} and ${b}`,
  betweenWhy: (zone) => `Your ${zone} decides which of the two fits better.`,
  noSizeFits: (zone, end) =>
    end === "above_largest"
      ? `Your ${zone} is above this chart's largest size: even the largest may be tight.`
      : `Your ${zone} is below this chart's smallest size: even the smallest may be loose.`,
  zones: "How it fits",
  zoneRow: (zone, body, interval) => `${zone}: you ${body}, size ${interval}`,
  entered: "you measured",
  estimated: "estimated",
  levels: {
    tight: "Tight",
    slightly_tight: "Slightly tight",
    good: "Good fit",
    slightly_loose: "Slightly loose",
    loose: "Loose",
  },
  reasonInside: (zone, body, size, interval) => `${zone} ${body} is inside ${size} (${interval}).`,
  reasonNear: (zone, body, size, interval, side) =>
    `${zone} ${body} is near the ${side === "hi" ? "top" : "bottom"} of ${size} (${interval}), so ${side === "hi" ? "slightly snug" : "slightly roomy"} there.`,
  reasonOutside: (zone, body, size, interval, side) =>
    `${zone} ${body} is ${side === "hi" ? "above" : "below"} ${size} (${interval}), so ${side === "hi" ? "tight" : "loose"} there.`,
  reasonJust: (zone, body, size, interval, side) =>
    `${zone} ${body} is just ${side === "hi" ? "above" : "below"} ${size} (${interval}), so ${side === "hi" ? "slightly snug" : "slightly roomy"} there.`,
  reasonFrom: (inputs) => `Worked out from ${inputs}.`,
  and: (list) => new Intl.ListFormat("en", { type: "conjunction" }).format(list),
  otherSizes: "Choose a size",
  sizeButton: (size, pct) => `${size}, ${pct}`,
  selected: (size) => `Selected: ${size}`,
  addToCart: (size) => `Add ${size} to cart`,
  seeBody: "See my body",
  bodyLoading: "Loading your 3D body…",
  bodyTitle: "Your body with the chart's tape lines",
  bodyViews: "View",
  front: "Front",
  side: "Side",
  back: "Back",
  legend: "Tape colours",
  remember: "Remember me on this device",
  forget: "Forget me",
  forgotten: "Your measurements were deleted from this device.",
  startOver: "Change my answers",
  retry: "Try again",
  outOfStock: "out of stock",
  errors: {
    chart: (url) => `The size chart could not be loaded (${url}). Please try again later.`,
    chartInvalid: (detail) => `This product's size chart is not valid: ${detail}`,
    engine: "The size advisor could not start. Please reload the page.",
    body: "The 3D body could not be shown on this device.",
    missing: (field) => `Please enter your ${field}.`,
    notNumber: (field) => `${field}: please enter a number.`,
    range: (field, lo, hi) => `${field} must be between ${lo} and ${hi}.`,
  },
};

const de = {
  ...en,
  facade: "Meine Größe finden",
  facadeDone: (size) => `Ihre Größe: ${size}`,
  title: "Ihre Größe finden",
  privacy: "Ihre Maße bleiben auf diesem Gerät. Nichts, was Sie eingeben, wird gesendet.",
  close: "Schließen",
  loading: "Größenberater wird geladen …",
  chartFor: (name) => `Größentabelle: ${name}`,
  sex: "Körper",
  female: "Weiblich",
  male: "Männlich",
  height: "Größe",
  weight: "Gewicht",
  fit: "Gewünschte Passform",
  fitTight: "Eng anliegend",
  fitRegular: "Normal",
  fitLoose: "Locker",
  unitsHeight: "Einheit der Größe",
  unitsWeight: "Einheit des Gewichts",
  submit: "Meine Größe zeigen",
  next: "Dieses Maß verwenden",
  skip: "Überspringen",
  question: (n, of) => `Frage ${n} von ${of}`,
  optional: "Optional: Ein Maß mit dem Maßband macht die Antwort sicherer.",
  howTo: "So messen Sie",
  picture: (what) => `Wo das Maßband für ${what} liegt`,
  names: {
    chest_circumference: "Brustumfang",
    waist_circumference: "Taillenumfang",
    hip_circumference: "Hüftumfang",
    neck_circumference: "Halsumfang",
    thigh_circumference: "Oberschenkelumfang",
    crotch_height: "Innere Beinlänge",
    arm_length: "Armlänge",
    stature: "Körpergröße",
    body_mass: "Gewicht",
  },
  how: {
    chest_circumference:
      "Entspannt stehen, Arme unten. Das Maßband waagerecht um die stärkste Stelle der Brust legen, anliegend, nicht straff.",
    waist_circumference:
      "Das Maßband auf Höhe des Bauchnabels waagerecht um den Körper legen und nach normalem Ausatmen ablesen.",
    hip_circumference:
      "Füße zusammen. Das Maßband waagerecht um die stärkste Stelle des Gesäßes legen.",
    neck_circumference:
      "Das Maßband knapp unter dem Adamsapfel um den Hals legen, vorne leicht abfallend.",
    thigh_circumference: "Das Maßband direkt unter dem Schritt um einen Oberschenkel legen.",
    crotch_height: "Ohne Schuhe an eine Wand stellen. Vom Schritt senkrecht bis zum Boden messen.",
    arm_length:
      "Arm leicht gebeugt. Von der äußeren Schulterspitze über den Ellbogen bis zum Handgelenk messen.",
  },
  result: "Ihre Größe",
  sureHigh: "Sehr wahrscheinlich",
  sureMedium: "Wahrscheinlich",
  sureLow: "Unsicher",
  alternative: (size, pct) => `Nächstbeste: ${size} (${pct})`,
  between: (a, b) => `Zwischen ${a} und ${b}`,
  betweenWhy: (zone) => `Ihr ${zone} entscheidet, welche der beiden besser passt.`,
  noSizeFits: (zone, end) =>
    end === "above_largest"
      ? `Ihr ${zone} liegt über der größten Größe dieser Tabelle: auch sie kann eng sein.`
      : `Ihr ${zone} liegt unter der kleinsten Größe dieser Tabelle: auch sie kann weit sein.`,
  zones: "So passt es",
  zoneRow: (zone, body, interval) => `${zone}: Sie ${body}, Größe ${interval}`,
  entered: "gemessen",
  estimated: "geschätzt",
  levels: {
    tight: "Eng",
    slightly_tight: "Etwas eng",
    good: "Passt gut",
    slightly_loose: "Etwas weit",
    loose: "Weit",
  },
  reasonInside: (zone, body, size, interval) =>
    `${zone} ${body} liegt innerhalb von ${size} (${interval}).`,
  reasonNear: (zone, body, size, interval, side) =>
    `${zone} ${body} liegt am ${side === "hi" ? "oberen" : "unteren"} Rand von ${size} (${interval}), dort also ${side === "hi" ? "etwas knapp" : "etwas weit"}.`,
  reasonOutside: (zone, body, size, interval, side) =>
    `${zone} ${body} liegt ${side === "hi" ? "über" : "unter"} ${size} (${interval}), dort also ${side === "hi" ? "eng" : "weit"}.`,
  reasonJust: (zone, body, size, interval, side) =>
    `${zone} ${body} liegt knapp ${side === "hi" ? "über" : "unter"} ${size} (${interval}), dort also ${side === "hi" ? "etwas knapp" : "etwas weit"}.`,
  reasonFrom: (inputs) => `Berechnet aus ${inputs}.`,
  and: (list) => new Intl.ListFormat("de", { type: "conjunction" }).format(list),
  otherSizes: "Größe wählen",
  selected: (size) => `Gewählt: ${size}`,
  addToCart: (size) => `${size} in den Warenkorb`,
  seeBody: "Meinen Körper zeigen",
  bodyLoading: "Ihr 3D-Körper wird geladen …",
  bodyTitle: "Ihr Körper mit den Maßbändern der Tabelle",
  bodyViews: "Ansicht",
  front: "Vorne",
  side: "Seite",
  back: "Hinten",
  legend: "Farben der Maßbänder",
  remember: "Auf diesem Gerät merken",
  forget: "Meine Daten löschen",
  forgotten: "Ihre Maße wurden von diesem Gerät gelöscht.",
  startOver: "Angaben ändern",
  retry: "Erneut versuchen",
  outOfStock: "nicht vorrätig",
  errors: {
    chart: (url) =>
      `Die Größentabelle konnte nicht geladen werden (${url}). Bitte später erneut versuchen.`,
    chartInvalid: (detail) => `Die Größentabelle dieses Artikels ist ungültig: ${detail}`,
    engine: "Der Größenberater konnte nicht starten. Bitte die Seite neu laden.",
    body: "Der 3D-Körper kann auf diesem Gerät nicht angezeigt werden.",
    missing: (field) => `Bitte ${field} eingeben.`,
    notNumber: (field) => `${field}: Bitte eine Zahl eingeben.`,
    range: (field, lo, hi) => `${field} muss zwischen ${lo} und ${hi} liegen.`,
  },
};

const kCatalogues = { en, de };

/** The catalogue for a BCP 47 locale (its language), English when there is none. */
export function messagesFor(locale) {
  const language = String(locale || "en")
    .toLowerCase()
    .split(/[-_]/)[0];
  return kCatalogues[language] ?? en;
}

export const kLanguages = Object.keys(kCatalogues);
