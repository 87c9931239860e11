// What the status line says while a model file arrives (engine.onProgress): how much has loaded,
// and nothing once it has all arrived.
const kb = (bytes) => Math.round(bytes / 1024).toLocaleString("en");

export function progressText({ loaded, total }) {
  if (loaded === null || loaded === undefined) return "";
  if (!total) return `model ${kb(loaded)} KB loaded`;
  if (loaded >= total) return "";
  const percent = Math.floor((100 * loaded) / total);
  return `model ${percent} % loaded (${kb(loaded)} of ${kb(total)} KB)`;
}
