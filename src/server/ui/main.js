"use strict";
// The view tabs, the keyboard shortcuts, and start-up (loaded last).

// ---------------------------------------------------------------- tabs and keys

const views = ["runup", "steady", "compare", "signal", "ident"];
function show(view) {
  for (const v of views) {
    $(`#view-${v}`).hidden = v !== view;
    $(`#tab-${v}`).setAttribute("aria-selected", String(v === view));
    $(`#tab-${v}`).tabIndex = v === view ? 0 : -1;
  }
  if (location.hash !== `#${view}`) history.replaceState(null, "", `${location.pathname}${location.search}#${view}`);
  window.dispatchEvent(new Event("resize"));
}
for (const v of views) $(`#tab-${v}`).addEventListener("click", () => show(v));
$("#tabs").addEventListener("keydown", (e) => {
  const i = views.findIndex((v) => $(`#tab-${v}`) === document.activeElement);
  if (i < 0 || (e.key !== "ArrowRight" && e.key !== "ArrowLeft")) return;
  const j = (i + (e.key === "ArrowRight" ? 1 : views.length - 1)) % views.length;
  show(views[j]);
  $(`#tab-${views[j]}`).focus();
});
document.addEventListener("keydown", (e) => {
  if (e.altKey && e.key >= "1" && e.key <= String(views.length)) {
    show(views[Number(e.key) - 1]);
    e.preventDefault();
  } else if (e.key === "Escape" && runup.controller) runup.controller.abort();
});

buildModelPanel();
show(views.includes(location.hash.slice(1)) ? location.hash.slice(1) : "runup");
checkApi();
