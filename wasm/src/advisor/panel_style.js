// The dialog's styles. Themable through custom properties (--bodyfit-*) on the element and its
// parts (::part(dialog), ::part(primary) …; docs/size-advisor.md lists them). Every target is at
// least 44 px high (WCAG 2.2 asks 24), focus is always visible, and a verdict is an icon and a
// word as well as a colour.
export const kPanelStyle = `
dialog{box-sizing:border-box;width:min(560px,calc(100vw - 16px));max-height:calc(100dvh - 16px);
padding:0;border:0;border-radius:var(--bodyfit-radius,6px);color:var(--bodyfit-fg,#1d2127);
background:var(--bodyfit-bg,#fff);font:var(--bodyfit-font,16px/1.45 system-ui,sans-serif);
box-shadow:0 10px 40px rgba(0,0,0,.3);overflow:auto}
dialog::backdrop{background:rgba(20,24,30,.55)}
dialog header{display:flex;align-items:center;justify-content:space-between;gap:8px;padding:12px 16px;
border-bottom:1px solid var(--bodyfit-line,#d5d9de);position:sticky;top:0;background:inherit;z-index:1}
dialog h2{margin:0;font-size:1.2em}
dialog h3{margin:16px 0 8px;font-size:1.05em}
dialog .body{padding:12px 16px 16px}
dialog .note{color:var(--bodyfit-muted,#4a525c);font-size:.9em;margin:4px 0 12px}
dialog label,dialog legend{display:block;font-weight:600;margin:0 0 4px}
dialog fieldset{border:0;padding:0;margin:0 0 14px;min-width:0}
dialog .row{display:flex;flex-wrap:wrap;gap:8px;align-items:end}
dialog .row>*{flex:0 0 auto}
dialog .unit{display:flex;align-items:center;gap:6px}
dialog input[type=text],dialog select{box-sizing:border-box;min-height:44px;padding:8px 10px;font:inherit;
border:1px solid var(--bodyfit-line-strong,#6b747e);border-radius:4px;background:#fff;color:inherit}
dialog input[type=text]{width:6.5em}
dialog input[aria-invalid=true]{border:2px solid var(--bodyfit-error,#b3261e)}
dialog .choices{display:flex;flex-wrap:wrap;gap:8px}
dialog .choices label{display:flex;align-items:center;gap:6px;min-height:44px;padding:0 12px;font-weight:400;
border:1px solid var(--bodyfit-line-strong,#6b747e);border-radius:22px;cursor:pointer}
dialog .choices input{width:24px;height:24px;margin:0}
dialog .check{display:flex;align-items:center;gap:8px;min-height:44px;font-weight:400}
dialog .check input{width:24px;height:24px;margin:0}
dialog button{box-sizing:border-box;min-height:44px;min-width:44px;padding:0 16px;font:inherit;cursor:pointer;
border-radius:var(--bodyfit-radius,6px);border:1px solid var(--bodyfit-line-strong,#6b747e);
background:var(--bodyfit-bg,#fff);color:inherit}
dialog button.primary{background:var(--bodyfit-accent,#1f5fbf);color:var(--bodyfit-accent-fg,#fff);border-color:transparent}
dialog button:disabled{cursor:not-allowed;opacity:.6}
dialog button[aria-pressed=true]{outline:3px solid var(--bodyfit-accent,#1f5fbf);outline-offset:-3px;font-weight:700}
dialog :focus-visible{outline:3px solid var(--bodyfit-focus,#ffbf47)!important;outline-offset:2px!important}
dialog .actions{display:flex;flex-wrap:wrap;gap:8px;margin-top:14px}
dialog .error{color:var(--bodyfit-error,#b3261e);font-weight:600;margin:6px 0}
dialog .error:empty{display:none}
dialog .big{font-size:2.2em;font-weight:700;line-height:1.1;margin:0}
dialog .sure{font-size:1.05em;margin:4px 0}
dialog table{border-collapse:collapse;width:100%;font-size:.95em}
dialog th,dialog td{text-align:left;padding:6px 4px;border-bottom:1px solid var(--bodyfit-line,#d5d9de);vertical-align:top}
dialog .verdict{display:inline-flex;align-items:center;gap:6px;white-space:nowrap}
dialog .icon{display:inline-grid;place-items:center;min-width:1.6em;height:1.6em;border-radius:.8em;
color:#fff;font-weight:700;font-size:.85em;padding:0 .2em}
dialog .tight .icon{background:var(--bodyfit-tight,#b3261e)}
dialog .slightly_tight .icon{background:var(--bodyfit-slightly-tight,#a04d00)}
dialog .good .icon{background:var(--bodyfit-good,#17703a)}
dialog .slightly_loose .icon{background:var(--bodyfit-slightly-loose,#1f5fbf)}
dialog .loose .icon{background:var(--bodyfit-loose,#5b3aa8)}
dialog .sizes{display:flex;flex-wrap:wrap;gap:8px}
dialog .sizes button{display:flex;flex-direction:column;align-items:center;justify-content:center;line-height:1.2;padding:4px 10px}
dialog .sizes small{font-size:.75em}
dialog .how{display:grid;grid-template-columns:128px 1fr;gap:12px;align-items:start;margin:8px 0 14px}
dialog .how svg{width:128px;height:auto;background:var(--bodyfit-picture-bg,#f1f3f5);border-radius:4px}
dialog .view{position:relative;height:min(420px,60dvh);background:#e9ecef;border-radius:4px;overflow:hidden;touch-action:none}
dialog .view canvas{display:block;width:100%;height:100%}
dialog .legend{display:flex;flex-wrap:wrap;gap:6px 14px;margin:8px 0;padding:0;list-style:none}
dialog .visually{position:absolute;width:1px;height:1px;overflow:hidden;clip:rect(0 0 0 0);white-space:nowrap}
@media (max-width:480px){dialog{width:100vw;max-width:100vw;max-height:100dvh;height:100dvh;border-radius:0;margin:0}}
`;
