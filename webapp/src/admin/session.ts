/**
 * How the dashboard proves who it is, in one place: the admin client asks the session for
 * the headers of each request and tells it when the server no longer knows the caller.
 *
 * Today the bearer token of ``POST /admin/login``, kept in memory only (a reload signs
 * out; nothing lies in storage for a script to read); short-lived, replaced by the admin
 * client's refreshes (``begin`` again) and revoked on the server at sign-out. A cookie
 * session with a CSRF header replaces this class without touching the pages.
 */
export interface AdminSession {
  readonly signedIn: boolean;
  /** Headers that authenticate a request. */
  headers(): Record<string, string>;
  /** After a successful login: what the server answered. */
  begin(token: string): void;
  /** Sign out (the user asked, or the server refused the credentials). */
  end(): void;
  /** Called whenever the session ends. */
  onEnd(listener: () => void): () => void;
}

export class BearerSession implements AdminSession {
  private token: string | null = null;
  private readonly listeners = new Set<() => void>();

  get signedIn(): boolean {
    return this.token !== null;
  }

  headers(): Record<string, string> {
    return this.token ? { Authorization: `Bearer ${this.token}` } : {};
  }

  begin(token: string): void {
    this.token = token;
  }

  end(): void {
    const was = this.token !== null;
    this.token = null;
    if (was) for (const listener of [...this.listeners]) listener();
  }

  onEnd(listener: () => void): () => void {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }
}
