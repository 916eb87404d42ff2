/// <reference types="vitest/config" />
import { readFileSync } from "node:fs";
import { defineConfig, type Plugin } from "vite";

/** The icon sprite (src/ui/icons.svg), one file for both pages: put in place of the
 * pages' ``<!-- icons: ... -->`` comment (an inline SVG, no script: the CSP holds). */
function iconSprite(): Plugin {
  const sprite = readFileSync(`${import.meta.dirname}/src/ui/icons.svg`, "utf8").trim();
  return { name: "icon-sprite", transformIndexHtml: (html) => html.replace(/<!-- icons: [^>]*-->/, sprite) };
}

// Two pages, one build (shared chunks: three.js, the view and model layers): the worker's
// editor (index.html) at "/" and the admin dashboard (admin/index.html) at "/admin/".
// FastAPI serves dist/ (server/main.py). `npm run dev` proxies the API to a server started
// with `robobarista serve`.
export default defineConfig({
  plugins: [iconSprite()],
  build: {
    outDir: "dist",
    emptyOutDir: true,
    sourcemap: true,
    chunkSizeWarningLimit: 1000,
    rollupOptions: { input: { editor: `${import.meta.dirname}/index.html`, admin: `${import.meta.dirname}/admin/index.html` } },
  },
  server: { proxy: { "/api": "http://127.0.0.1:8000" } },
  test: { environment: "node", include: ["tests/**/*.test.ts"] },
});
