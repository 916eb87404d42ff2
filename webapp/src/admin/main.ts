/** The admin dashboard: boot the app into #admin. */
import "../styles.css";
import "./admin.css";
import { AdminApp } from "./app";

const root = document.getElementById("admin");
if (root) new AdminApp(root).start();
