// The page's two DOM helpers: an element by id, and a new element with its attributes and children.
export const $ = (id) => document.getElementById(id);

// el('td', {class: 'num', text: '12.3'}, child...): 'class' sets className, 'text' textContent,
// 'checked' the property; anything else is an attribute.
export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k === 'text') e.textContent = v;
    else if (k === 'checked') e.checked = v;
    else e.setAttribute(k, v);
  }
  e.append(...children);
  return e;
}
