// The notice over the viewer: a non-fatal problem (a failed estimate, an ignored import, a
// crashed worker) in plain words, with Retry when there is something to retry. The body stays on
// screen. Errors are shown by their code (error_text.js), never by parsing their messages.
import { kErrorText, kDefaultErrorText, errorCode } from "./error_text.js";

export class NoticePanel {
  /**
   * elements: {panel, text, retry, close}; onError({code, message}) hears of every error shown
   * (the page's test hook keeps the last one).
   */
  constructor(elements, onError) {
    this.elements = elements;
    this.onError = onError;
    this.retryAction = null;
    elements.retry.addEventListener("click", () => {
      const action = this.retryAction;
      this.hide();
      action?.();
    });
    elements.close.addEventListener("click", () => this.hide());
  }

  /** Shows a sentence, or an error by its code; `retry` (a function) adds the Retry button. */
  show(errOrText, retry = null) {
    const { panel, text, retry: retryButton } = this.elements;
    if (typeof errOrText === "string") {
      text.textContent = errOrText;
    } else {
      const code = errorCode(errOrText);
      this.onError({ code, message: errOrText?.message ?? String(errOrText) });
      console.warn("bodyfit:", errOrText);
      text.textContent = kErrorText[code] ?? kDefaultErrorText;
    }
    this.retryAction = retry;
    retryButton.hidden = retry === null;
    panel.hidden = false;
  }

  hide() {
    this.elements.panel.hidden = true;
    this.retryAction = null;
  }
}
