/** The crowd worker's editor: boot the app flow into #app. */
import "./styles.css";
import { App } from "./ui/app";

const root = document.getElementById("app");
if (root) {
  const app = new App(root);
  app.start().catch((error: unknown) => {
    console.error(error);
    root.textContent = `Something went wrong: ${error instanceof Error ? error.message : String(error)}. Reload the page — your work is saved.`;
  });
}
