// Drag-and-drop of a file anywhere on the page, with an overlay while a file is held over it.

/** Calls onFile(file) for a dropped file; shows `overlay` while files are dragged over the page. */
export function wireDropTarget(overlay, onFile) {
  const hasFiles = (e) => [...(e.dataTransfer?.types ?? [])].includes("Files");
  // dragenter/dragleave fire for every child crossed: count them to know when the drag left.
  let depth = 0;
  window.addEventListener("dragenter", (e) => {
    if (!hasFiles(e)) return;
    depth++;
    overlay.hidden = false;
  });
  window.addEventListener("dragleave", () => {
    depth = Math.max(0, depth - 1);
    if (depth === 0) overlay.hidden = true;
  });
  window.addEventListener("dragover", (e) => {
    if (hasFiles(e)) e.preventDefault(); // allows the drop
  });
  window.addEventListener("drop", (e) => {
    if (!hasFiles(e)) return;
    e.preventDefault();
    depth = 0;
    overlay.hidden = true;
    const [file] = e.dataTransfer.files;
    if (file) onFile(file);
  });
}
