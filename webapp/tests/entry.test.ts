import { describe, expect, it } from "vitest";
import { MTURK_PREVIEW, isPreview, parseEntry, readEntry } from "../src/model/entry";

describe("parseEntry", () => {
  it("reads an invite; a participant beside it is never sent (a personal code names its own)", () => {
    expect(parseEntry("?invite=abc.DEF-123")).toEqual({ marketplace: "invite", invite: "abc.DEF-123" });
    expect(parseEntry("invite=abc&participant=victim")).toEqual({ marketplace: "invite", invite: "abc" });
  });

  it("reads MTurk's ExternalQuestion parameters", () => {
    const q = "?assignmentId=A1&hitId=H1&workerId=W1&turkSubmitTo=https%3A%2F%2Fworkersandbox.mturk.com";
    expect(parseEntry(q)).toEqual({
      marketplace: "mturk",
      assignmentId: "A1",
      hitId: "H1",
      workerId: "W1",
      turkSubmitTo: "https://workersandbox.mturk.com",
    });
    expect(isPreview(parseEntry(q)!)).toBe(false);
  });

  it("reads MTurk's preview, which has no worker", () => {
    const entry = parseEntry(`?assignmentId=${MTURK_PREVIEW}&hitId=H1`);
    expect(entry).toEqual({ marketplace: "mturk", assignmentId: MTURK_PREVIEW, hitId: "H1" });
    expect(isPreview(entry!)).toBe(true);
  });

  it("reads Prolific's parameters", () => {
    const entry = parseEntry("?PROLIFIC_PID=p1&STUDY_ID=s1&SESSION_ID=x1&other=1");
    expect(entry).toEqual({ marketplace: "prolific", PROLIFIC_PID: "p1", STUDY_ID: "s1", SESSION_ID: "x1" });
    expect(isPreview(entry!)).toBe(false);
  });

  it("passes a study link's token to MTurk and Prolific entries, and refuses a damaged one", () => {
    expect(parseEntry("?link=Abc_def-123456&assignmentId=A&hitId=H&workerId=W")).toEqual({ marketplace: "mturk", assignmentId: "A", hitId: "H", workerId: "W", link: "Abc_def-123456" });
    expect(parseEntry("?link=Abc_def-123456&PROLIFIC_PID=p&STUDY_ID=s&SESSION_ID=x")).toEqual({ marketplace: "prolific", PROLIFIC_PID: "p", STUDY_ID: "s", SESSION_ID: "x", link: "Abc_def-123456" });
    const damaged = readEntry("?link=ab%3Ccd&PROLIFIC_PID=p&STUDY_ID=s&SESSION_ID=x");
    expect(damaged.ok).toBe(false);
    expect(damaged.ok ? "" : damaged.problem).toMatch(/link= part is damaged/);
  });

  it("prefers MTurk over Prolific over invite when a link carries several", () => {
    expect(parseEntry("?invite=c&assignmentId=A&hitId=H&workerId=W")?.marketplace).toBe("mturk");
    expect(parseEntry("?invite=c&PROLIFIC_PID=p&STUDY_ID=s&SESSION_ID=x")?.marketplace).toBe("prolific");
  });

  it("refuses garbage, saying what is wrong", () => {
    const cases: [string, RegExp][] = [
      ["", /needs an entry link/],
      ["?foo=bar", /needs an entry link/],
      ["?invite=", /needs an entry link/],
      ["?assignmentId=A1&hitId=H1", /missing workerId/],
      ["?assignmentId=A1&workerId=W", /missing hitId/],
      ["?assignmentId=A%2F1&hitId=H&workerId=W", /assignmentId must be/],
      ["?assignmentId=A&hitId=H&workerId=W&turkSubmitTo=javascript:alert(1)", /turkSubmitTo/],
      ["?PROLIFIC_PID=p&STUDY_ID=s", /missing SESSION_ID/],
      ["?PROLIFIC_PID=p%20q&STUDY_ID=s&SESSION_ID=x", /PROLIFIC_PID must be/],
      [`?invite=${"x".repeat(501)}`, /too long/],
      [`?PROLIFIC_PID=${"p".repeat(101)}&STUDY_ID=s&SESSION_ID=x`, /PROLIFIC_PID must be/],
    ];
    for (const [q, problem] of cases) {
      const result = readEntry(q);
      expect(result.ok, q).toBe(false);
      if (!result.ok) expect(result.problem, q).toMatch(problem);
      expect(parseEntry(q), q).toBeNull();
    }
  });
});
