/// <reference types="vitest/config" />
import { defineConfig } from "vite";

// The built files go to dist/, which FastAPI serves at "/" (server/main.py).
// `npm run dev` proxies the API to a server started with `robobarista serve`.
export default defineConfig({
  build: { outDir: "dist", emptyOutDir: true, sourcemap: true, chunkSizeWarningLimit: 1000 },
  server: { proxy: { "/api": "http://127.0.0.1:8000" } },
  test: { environment: "node", include: ["tests/**/*.test.ts"] },
});
