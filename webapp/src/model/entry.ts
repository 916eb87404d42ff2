/**
 * The entry link's URL query → the body of ``POST /sessions``.
 *
 *   ?invite=CODE                                                   invite (plain or personal)
 *   ?assignmentId=&hitId=&workerId=&turkSubmitTo=                  MTurk ExternalQuestion
 *   ?PROLIFIC_PID=&STUDY_ID=&SESSION_ID=                           Prolific
 *
 * A study's MTurk and Prolific links also carry ``link=TOKEN`` (which study, which link).
 *
 * MTurk's ``assignmentId=ASSIGNMENT_ID_NOT_AVAILABLE`` is the preview (no worker yet).
 * When a link carries several, MTurk wins over Prolific over invite: the marketplace that
 * opened the page is the one to report completion to. Values are checked as the server
 * checks them, so a garbled link is reported here rather than as a 422.
 */
import type { EntryCreate } from "../api/client";

export type { EntryCreate };
export const MTURK_PREVIEW = "ASSIGNMENT_ID_NOT_AVAILABLE";

const EXTERNAL_ID = /^[A-Za-z0-9_.:-]{1,100}$/;
const LINK_TOKEN = /^[A-Za-z0-9_-]{8,64}$/;

export type EntryResult = { ok: true; entry: EntryCreate } | { ok: false; problem: string };

/** The body of POST /sessions, or why the link cannot start a session. */
export function readEntry(search: string): EntryResult {
  const params = new URLSearchParams(search);
  const get = (name: string): string | null => {
    const v = params.get(name);
    return v === null || v.trim() === "" ? null : v.trim();
  };
  const bad = (problem: string): EntryResult => ({ ok: false, problem });
  const ids = (names: string[]): string | null => {
    const missing = names.filter((n) => get(n) === null);
    if (missing.length) return `the link is missing ${missing.join(", ")}`;
    const wrong = names.filter((n) => !EXTERNAL_ID.test(get(n)!));
    return wrong.length ? `${wrong.join(", ")} must be 1–100 letters, digits, '_', '-', '.' or ':'` : null;
  };

  const link = get("link");
  if (link !== null && !LINK_TOKEN.test(link)) return bad("the link's link= part is damaged: open the link exactly as given");
  const withLink = link !== null ? { link } : {};
  if (params.has("assignmentId") || params.has("hitId")) {
    const assignmentId = get("assignmentId");
    const preview = assignmentId === MTURK_PREVIEW;
    const problem = ids(preview ? ["assignmentId", "hitId"] : ["assignmentId", "hitId", "workerId"]);
    if (problem) return bad(problem);
    const workerId = get("workerId");
    if (workerId !== null && !EXTERNAL_ID.test(workerId)) return bad("workerId must be 1–100 letters, digits, '_', '-', '.' or ':'");
    const turkSubmitTo = get("turkSubmitTo");
    if (turkSubmitTo !== null && (turkSubmitTo.length > 300 || !/^https:\/\/[^/\s]+\/?$/.test(turkSubmitTo))) {
      return bad("turkSubmitTo must be the https address of an MTurk site");
    }
    return {
      ok: true,
      entry: {
        marketplace: "mturk",
        assignmentId: assignmentId!,
        hitId: get("hitId")!,
        ...(workerId !== null ? { workerId } : {}),
        ...(turkSubmitTo !== null ? { turkSubmitTo } : {}),
        ...withLink,
      },
    };
  }
  if (params.has("PROLIFIC_PID") || params.has("STUDY_ID") || params.has("SESSION_ID")) {
    const problem = ids(["PROLIFIC_PID", "STUDY_ID", "SESSION_ID"]);
    if (problem) return bad(problem);
    return {
      ok: true,
      entry: { marketplace: "prolific", PROLIFIC_PID: get("PROLIFIC_PID")!, STUDY_ID: get("STUDY_ID")!, SESSION_ID: get("SESSION_ID")!, ...withLink },
    };
  }
  const invite = get("invite");
  if (invite !== null) {
    if (invite.length > 500) return bad("the invite code is too long");
    // A personal invite's code names its participant: a participant= beside it is not sent.
    return { ok: true, entry: { marketplace: "invite", invite } };
  }
  return bad("this page needs an entry link: an invite code, or an MTurk or Prolific link");
}

/** URL query (``location.search``) → POST /sessions body, or null if it is not an entry link. */
export function parseEntry(search: string): EntryCreate | null {
  const result = readEntry(search);
  return result.ok ? result.entry : null;
}

/** MTurk's preview: show the task, store nothing, ask to accept the HIT. */
export function isPreview(entry: EntryCreate): boolean {
  return entry.marketplace === "mturk" && entry.assignmentId === MTURK_PREVIEW;
}
