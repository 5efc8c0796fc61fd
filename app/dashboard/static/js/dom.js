/* The page's elements.  Text a user typed (case names, monitor names, messages) is only ever put into
 * the page as text (``el``'s strings become text nodes), never as HTML. */

export const $ = (id) => document.getElementById(id);

/** An element with properties and children; strings become text nodes (never HTML). */
export function el(tag, props = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(props)) {
    if (value === undefined || value === null || value === false) continue;
    if (key === "class") node.className = value;
    else if (key === "text") node.textContent = value;
    else if (key === "dataset") Object.assign(node.dataset, value);
    else if (key.startsWith("on")) node.addEventListener(key.slice(2), value);
    else if (key in node && typeof value !== "string") node[key] = value;
    else node.setAttribute(key, value === true ? "" : value);
  }
  for (const child of children.flat()) {
    if (child === null || child === undefined || child === false) continue;
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}

/** Replace a select's options by ``options`` ([value, text]) unless it has them; keep its value where it
 * can, else the first. */
export function setOptions(select, options) {
  const values = options.map(([v]) => v);
  if ([...select.options].map((o) => o.value).join("|") === values.join("|")) return;
  const keep = select.value;
  select.replaceChildren(...options.map(([value, text]) => el("option", { value, text })));
  select.value = values.includes(keep) ? keep : values[0] ?? "";
}

let toastTimer = null;
export function toast(message, bad = false) {
  const box = $("toast");
  box.textContent = message;
  box.classList.toggle("bad", bad);
  box.hidden = false;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { box.hidden = true; }, bad ? 8000 : 3500);
}

export function saveBlob(blob, filename) {
  const url = URL.createObjectURL(blob);
  const a = el("a", { href: url, download: filename });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}
