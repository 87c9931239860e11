// "Remember me": the one place the advisor writes anything outside memory. A profile is saved to
// this origin's localStorage only while the shopper has ticked "remember me", and "forget me"
// (or unticking) deletes it. Nothing is ever sent: there is no network code here.
const kKey = "bodyfit-size-advisor";

export function loadProfile() {
  try {
    const text = globalThis.localStorage?.getItem(kKey);
    const profile = text ? JSON.parse(text) : null;
    return profile && typeof profile === "object" ? profile : null;
  } catch {
    return null; // storage blocked (privacy mode) or a damaged entry: start afresh
  }
}

export function saveProfile(profile) {
  try {
    globalThis.localStorage?.setItem(kKey, JSON.stringify(profile));
  } catch {
    // storage full or blocked: remembering is a convenience, the advisor works without it
  }
}

export function forgetProfile() {
  try {
    globalThis.localStorage?.removeItem(kKey);
  } catch {
    // nothing stored where storage is blocked
  }
}
